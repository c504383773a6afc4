# Chapters are numbered by Sphinx (numbered: true): write a chapter's title as "# Title", without
# its number. The numbering runs on across the numbered parts; the appendices and the reference
# pages are not numbered.
format: jb-book
root: book/intro
parts:
  - caption: Reproducing the paper
    numbered: true
    chapters:
      - file: book/01_model
      - file: book/02_dimensional
      - file: book/03_nondimensional
      - file: book/04_applications
  - caption: Exploring
    numbered: true
    chapters:
      - file: book/05_explorer
  - caption: Beyond the paper
    numbered: true
    chapters:
      - file: book/06_full_deployment
      - file: book/07_convergence
      - file: book/08_friction
      - file: book/09_design
      - file: book/10_dispersion
      - file: book/11_gravity
      - file: book/12_duration
      - file: book/13_massive_tether
      - file: book/14_eccentric_orbit
  - caption: Reference
    chapters:
      - file: book/notation
      - file: book/figure_index
      - file: book/references
  - caption: Appendices
    chapters:
      - file: book/a1_ad_offset
      - file: book/a2_convergence_details
      - file: book/a3_gravity_thresholds
      - file: book/a4_design_cli
      - file: book/a5_dispersion_details
