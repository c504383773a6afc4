# Jupyter Book 1.x. Chapters are executed beforehand by papermill (tools/build_book.py),
# so execution is off here; every asset is served from the site itself (no CDN).
title: "Deploying tethered satellites: a reproduction and beyond"
author: tetherlib developers
copyright: "2026"
only_build_toc_files: true
exclude_patterns: [_build, _staging, node_modules, .venv, .cache, .pytest_cache, "**/_static_local/**",
                   "**.ipynb_checkpoints", tests, benchmarks, tools]

execute:
  execute_notebooks: "off"

# Citations (sphinxcontrib-bibtex, bundled with jupyter-book): {cite:p}`key` / {cite:t}`key` in the text,
# entries in references.bib at the repository root (the Sphinx source is _staging/, one level below it),
# the list on book/references.md. Numbered labels, as the journal does.
bibtex_bibfiles: ["../references.bib"]
bibtex_reference_style: label

repository:
  url: ""

html:
  favicon: book/_static_local/favicon.svg
  use_repository_button: false
  use_issues_button: false
  use_edit_page_button: false

launch_buttons:
  notebook_interface: classic
  binderhub_url: ""
  jupyterhub_url: ""
  thebe: false
  colab_url: ""

parse:
  myst_enable_extensions: [dollarmath, amsmath, colon_fence]

sphinx:
  local_extensions:
    dedup_js: _ext          # Sphinx 7.4 lists inline scripts twice (see _ext/dedup_js.py)
    numbering: _ext         # appendix and front-page numbers (see _ext/numbering.py and below)
  config:
    # Figures and tables numbered per chapter (Fig. 3.2) and referred to with {numref}.
    numfig: true
    numfig_secnum_depth: 1
    numfig_format: {figure: "Fig. %s", table: "Table %s", code-block: "Listing %s", section: "Section %s"}
    # The pages outside the numbered chapters (_ext/numbering.py), never in one bare sequence that would
    # collide with the paper's Figs. 2-11 and Table 1: an appendix numbers its items after the letter of
    # its title (Fig. B.1, Table B.2); the front page after "0" (Fig. 0.1); the reference pages (lists,
    # not exhibits) not at all.
    tetherlib_number_prefixes: {book/intro: "0"}
    tetherlib_unnumbered: [book/notation, book/figure_index, book/references]
    bibtex_default_style: plain
    # Filled by tools/build_book.py from node_modules; lands in _build/html/_static/.
    # Not a root-level _static/: jupyter-book would inject every .js in it on every page.
    html_static_path: ["book/_static_local"]
    html_css_files: ["tetherlib.css"]   # wide tables and long equations scroll (book/_static_local)
    html_context:
      default_mode: auto    # pydata-sphinx-theme logs a console error without it
    # One search box per page: the sidebar's. pydata-sphinx-theme also puts one in the header
    # (navbar_persistent); these options replace the ones jupyter-book derives from html: above,
    # so they repeat them.
    html_theme_options:
      navbar_persistent: []
      search_bar_text: "Search this book..."
      home_page_in_toc: true
      repository_url: ""
      extra_footer: ""
      announcement: ""
      analytics: {}
      use_repository_button: false
      use_issues_button: false
      use_edit_page_button: false
      launch_buttons:
        notebook_interface: classic
        binderhub_url: ""
        jupyterhub_url: ""
        thebe: false
        colab_url: ""
    nb_render_markdown_format: myst   # Markdown outputs (computed tables, math) rendered like the text
    mathjax_path: "offline/mathjax/tex-mml-chtml.js"
    # Equation numbers 0.4em from the column's right edge, not MathJax's 0.8em: MathJax keeps that
    # indent on both sides of a numbered equation, so it decides whether Eqs. (1)-(7) fit a phone.
    mathjax3_config: {tex: {tagIndent: "0.4em"}}
    # Deferred: the page's text is shown before the widget manager (3.6 MB) is run; the last script renders
    # the widgets as soon as the manager is ready, not on the page's load event (book/js/render-widgets.js).
    nb_ipywidgets_js:
      "offline/require.js": {"defer": "defer"}
      "offline/require-config.js": {"defer": "defer"}
      "offline/html-manager/dist/embed-amd.js": {"defer": "defer"}
      "offline/render-widgets.js": {"defer": "defer"}
