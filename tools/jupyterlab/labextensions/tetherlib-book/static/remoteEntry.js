/*
 * tetherlib-book: the parts of the book's MyST that jupyterlab-myst does not render, in `make lab`'s JupyterLab.
 *
 * jupyterlab-myst renders the chapters' Markdown (directives, roles, math, dropdowns, the {table} directives the
 * chapters print), but it knows nothing of what myst-nb adds at the book's build, so that in Lab
 *   - {glue:text}`key:format` and {glue:md}`key` show the key, not the value the chapter glued;
 *   - every table a code cell prints is "Table 1" (each output is numbered on its own), and a {numref} to it,
 *     or to a figure, is "not found";
 *   - a figure's caption and name, kept in its cell's metadata (mystnb.figure), are not shown at all;
 *   - {doc}`02_dimensional` links to a file that does not exist (the name without ".ipynb").
 * This plugin fills those in on the page, from the notebook itself, as myst-nb does at the build: glued values
 * from the notebook's glue outputs (formatted with Python's format mini-language, as myst-nb formats them),
 * tables and figures numbered in the notebook's order with the chapter's number ("Table 2.3", "Fig. 2.1"; the
 * chapter's number is that of its file name, the book's order), and references to them made into links.  It
 * only changes the page, never the notebook, so nothing of it is saved.  A value not glued yet (the chapter
 * has not run) shows its key in italics until the cell that glues it runs.
 *
 * No build step: the file is a module-federation container written by hand, the interface JupyterLab loads
 * a prebuilt extension through (window._JUPYTERLAB[name].init/get); the plugin needs no shared package, it
 * reaches the notebooks through the application's shell.  make lab adds the folder above this one to
 * JupyterLab's extension path (--LabApp.extra_labextensions_path).
 */
(function () {
  "use strict";

  var NAME = "tetherlib-book";
  var GLUE_ROLE = /\{glue(?::(text|md|any))?\}`([^`]+)`/g;
  var TARGET_DIRECTIVE = /^\s*(`{3,}|~{3,}|:{3,})\s*\{(table|list-table|csv-table|figure)\}/;
  var NAME_OPTION = /^\s*:name:\s*(\S+)/;
  var KIND = { table: "table", "list-table": "table", "csv-table": "table", figure: "figure" };
  var LABEL = { table: "Table", figure: "Fig." };

  // ---- Python's format() of a float, exactly: the double's decimal expansion rounded half to even ----------
  function decompose(x) {
    // x = mantissa * 2**exponent with integer mantissa (BigInt), x finite and > 0
    var view = new DataView(new ArrayBuffer(8));
    view.setFloat64(0, x);
    var high = view.getUint32(0), low = view.getUint32(4);
    var biased = (high >>> 20) & 0x7ff;
    var mantissa = (BigInt(high & 0xfffff) << 32n) | BigInt(low);
    if (biased === 0) {
      biased = 1;
    } else {
      mantissa |= 1n << 52n;
    }
    return { mantissa: mantissa, exponent: biased - 1075 };
  }

  function roundedScaled(x, power) {
    // round(x * 10**power) half to even, x > 0 finite, as a BigInt
    var d = decompose(x);
    var numerator = d.mantissa, denominator = 1n;
    if (d.exponent >= 0) {
      numerator <<= BigInt(d.exponent);
    } else {
      denominator <<= BigInt(-d.exponent);
    }
    if (power >= 0) {
      numerator *= 10n ** BigInt(power);
    } else {
      denominator *= 10n ** BigInt(-power);
    }
    var quotient = numerator / denominator, twice = 2n * (numerator % denominator);
    if (twice > denominator || (twice === denominator && quotient % 2n === 1n)) {
      quotient += 1n;
    }
    return quotient;
  }

  function fixedDigits(x, precision) {
    if (x === 0) {
      return precision > 0 ? "0." + "0".repeat(precision) : "0";
    }
    var digits = roundedScaled(x, precision).toString();
    if (precision === 0) {
      return digits;
    }
    digits = digits.padStart(precision + 1, "0");
    return digits.slice(0, -precision) + "." + digits.slice(-precision);
  }

  function scientific(x, precision) {
    // [digits with precision + 1 significant digits, decimal exponent]
    if (x === 0) {
      return ["0".repeat(precision + 1), 0];
    }
    var exponent = Math.floor(Math.log10(x));
    var digits = roundedScaled(x, precision - exponent).toString();
    if (digits.length > precision + 1) {
      exponent += 1;
      digits = roundedScaled(x, precision - exponent).toString();
    } else if (digits.length < precision + 1) {
      exponent -= 1;
      digits = roundedScaled(x, precision - exponent).toString();
    }
    return [digits, exponent];
  }

  function exponentText(exponent) {
    return (exponent < 0 ? "-" : "+") + String(Math.abs(exponent)).padStart(2, "0");
  }

  function formatFloat(value, spec) {
    var m = /^([+\- ]?)(,?)(?:\.(\d+))?([eEfFgG%])$/.exec(spec);
    if (!m) {
      return null;
    }
    var sign = m[1], grouping = m[2] === ",", type = m[4];
    var precision = m[3] === undefined ? 6 : parseInt(m[3], 10);
    var negative = value < 0 || Object.is(value, -0);  // NaN's sign is not kept: Python shows "nan"
    var x = Math.abs(value), body;
    if (!isFinite(type === "%" ? x * 100 : x)) {
      body = (isNaN(x) ? "nan" : "inf") + (type === "%" ? "%" : "");
    } else if (type === "%") {
      body = fixedDigits(x * 100, precision) + "%";
    } else if (type === "f" || type === "F") {
      body = fixedDigits(x, precision);
    } else if (type === "e" || type === "E") {
      var s = scientific(x, precision);
      body = s[0][0] + (precision > 0 ? "." + s[0].slice(1) : "") + "e" + exponentText(s[1]);
    } else {
      var p = precision === 0 ? 1 : precision;
      var t = scientific(x, p - 1), e = t[1];
      if (-4 <= e && e < p) {
        body = fixedDigits(x, p - 1 - e);
        if (body.indexOf(".") >= 0) {
          body = body.replace(/0+$/, "").replace(/\.$/, "");
        }
      } else {
        var mantissa = t[0][0] + (p > 1 ? "." + t[0].slice(1) : "");
        mantissa = mantissa.indexOf(".") >= 0 ? mantissa.replace(/0+$/, "").replace(/\.$/, "") : mantissa;
        body = mantissa + "e" + exponentText(e);
      }
    }
    if (type === "E" || type === "G") {
      body = body.toUpperCase();
    }
    if (grouping) {
      var parts = body.split(".");
      parts[0] = parts[0].replace(/\B(?=(\d{3})+(?!\d))/g, ",");
      body = parts.join(".");
    }
    return (negative ? "-" : sign === "+" ? "+" : sign === " " ? " " : "") + body;
  }

  function literal(text) {
    // what ast.literal_eval gives for the text/plain of a number or a string; null if neither
    var t = text.trim();
    if (/^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$/.test(t)) {
      return { number: Number(t), integer: /^[+-]?\d+$/.test(t) };
    }
    var q = /^(['"])([\s\S]*)\1$/.exec(t);
    if (q) {
      try {
        return { string: JSON.parse('"' + q[2].replace(/\\'/g, "'").replace(/"/g, '\\"') + '"') };
      } catch (error) {
        return { string: q[2] };
      }
    }
    return null;
  }

  function pythonFloat(text) {
    // float(text) for a text literal_eval does not read as a number: inf, nan, digits with underscores
    var t = text.trim().toLowerCase().replace(/(\d)_(?=\d)/g, "$1");
    var special = /^([+-]?)(inf|infinity|nan)$/.exec(t);
    if (special) {
      return special[2] === "nan" ? NaN : special[1] === "-" ? -Infinity : Infinity;
    }
    return /^[+-]?(\d+\.?\d*|\.\d+)(e[+-]?\d+)?$/.test(t) ? Number(t) : null;
  }

  function formatGlued(text, spec) {
    // myst-nb's format_plain_text: literal_eval, then format(value, spec); the text itself if that fails
    var value = literal(text);
    if (spec === "" || spec === "s" || /s$/.test(spec)) {
      if (value && value.string !== undefined) {
        return value.string;
      }
      return text.trim();
    }
    var number = value && value.number !== undefined ? value.number : pythonFloat(value && value.string !== undefined ? value.string : text);
    if (number !== null) {
      if (/^[+\- ]?,?d$/.test(spec)) {
        return formatFloat(Math.trunc(number), spec.replace(/d$/, ".0f"));
      }
      var formatted = formatFloat(number, spec);
      if (formatted !== null) {
        return formatted;
      }
    }
    return text.trim();
  }

  // ---- what the notebook holds ----------------------------------------------------------------------------------
  function joined(value) {
    return Array.isArray(value) ? value.join("") : typeof value === "string" ? value : "";
  }

  function outputsOf(model) {
    var found = [], outputs = model.outputs;
    if (!outputs || typeof outputs.get !== "function") {
      return found;
    }
    for (var i = 0; i < outputs.length; i++) {
      var output = outputs.get(i);
      found.push({ data: output.data || {}, metadata: output.metadata || {} });
    }
    return found;
  }

  function metadataOf(model, key) {
    if (typeof model.getMetadata === "function") {
      return model.getMetadata(key);
    }
    return model.metadata && model.metadata[key];
  }

  function directiveTargets(markdown, into) {
    // the tables and figures a piece of MyST defines, in order: [{kind, name}]
    var lines = markdown.split("\n"), open = null;
    for (var i = 0; i < lines.length; i++) {
      var start = TARGET_DIRECTIVE.exec(lines[i]);
      if (start) {
        open = { kind: KIND[start[2]], name: null };
        into.push(open);
        continue;
      }
      var name = open && NAME_OPTION.exec(lines[i]);
      if (name && !open.name) {
        open.name = name[1];
      } else if (open && !/^\s*:/.test(lines[i])) {
        open = null;
      }
    }
    return into;
  }

  function chapterNumber(path) {
    var m = /(?:^|\/)(\d+)_[^/]*\.ipynb$/.exec(path || "");
    return m ? String(parseInt(m[1], 10)) + "." : "";
  }

  function survey(panel) {
    // glued values, and every numbered target with its number and where it is shown
    var notebook = panel.content, prefix = chapterNumber(panel.context && panel.context.path);
    var glued = {}, targets = [], count = { table: 0, figure: 0 }, byName = {};
    notebook.widgets.forEach(function (cell) {
      var model = cell.model, type = model.type;
      var source = model.sharedModel ? model.sharedModel.getSource() : joined(model.value && model.value.text);
      var found = [];
      if (type === "markdown") {
        directiveTargets(source, found).forEach(function (t) {
          t.cell = cell;
          t.where = "markdown";
        });
      } else if (type === "code") {
        var mystnb = metadataOf(model, "mystnb") || {};
        var figure = mystnb.figure, figureDone = false;
        outputsOf(model).forEach(function (output, index) {
          var scrap = output.metadata.scrapbook;
          if (scrap && scrap.name) {
            var p = scrap.mime_prefix || "";
            glued[scrap.name] = { text: joined(output.data[p + "text/plain"]), markdown: joined(output.data[p + "text/markdown"]) };
            return;
          }
          var image = Object.keys(output.data).some(function (mime) { return mime.indexOf("image/") === 0; });
          if (image && figure && figure.caption && !figureDone) {
            figureDone = true;
            found.push({ kind: "figure", name: figure.name || null, cell: cell, where: "metadata", output: index,
                         caption: figure.caption, alt: (mystnb.image || {}).alt });
          }
          var markdown = joined(output.data["text/markdown"]);
          if (markdown) {
            directiveTargets(markdown, []).forEach(function (t) {
              t.cell = cell;
              t.where = "output";
              t.output = index;
              found.push(t);
            });
          }
        });
      }
      found.forEach(function (t) {
        count[t.kind] += 1;
        t.number = LABEL[t.kind] + "\u00a0" + prefix + count[t.kind];
        targets.push(t);
        if (t.name) {
          byName[t.name] = t;
        }
      });
    });
    return { glued: glued, targets: targets, byName: byName };
  }

  // ---- the page --------------------------------------------------------------------------------------------------
  function setText(node, text) {
    if (node.textContent !== text) {
      node.textContent = text;
    }
  }

  function renderedMarkdown(cell) {
    return cell.node.querySelector(".jp-MarkdownOutput, .jp-RenderedMarkdown, .myst");
  }

  function fillGlue(cell, glued) {
    var node = renderedMarkdown(cell);
    if (!node || cell.model.type !== "markdown") {
      return;
    }
    var roles = [], match, source = cell.model.sharedModel.getSource();
    GLUE_ROLE.lastIndex = 0;
    while ((match = GLUE_ROLE.exec(source))) {
      roles.push({ type: match[1] || "any", body: match[2] });
    }
    if (!roles.length) {
      return;
    }
    var spans = Array.prototype.filter.call(node.querySelectorAll("span"), function (span) {
      return span.dataset.tlGlue !== undefined ||
        (span.attributes.length === 0 && span.childNodes.length === 1 && span.firstChild.nodeType === 3);
    });
    roles.forEach(function (role) {
      var at = spans.findIndex(function (span) {
        return span.dataset.tlGlue === role.body || (span.dataset.tlGlue === undefined && span.textContent === role.body);
      });
      if (at < 0) {
        return;
      }
      var span = spans.splice(at, 1)[0];
      var cut = role.body.lastIndexOf(":");
      var key = role.body, spec = "";
      if (cut > 0 && (role.type !== "md" || /^(commonmark|gfm|myst)$/.test(role.body.slice(cut + 1)))) {
        key = role.body.slice(0, cut);
        spec = role.body.slice(cut + 1);
      }
      var value = glued[key];
      span.dataset.tlGlue = role.body;
      if (value) {
        var text = role.type === "md" && value.markdown ? value.markdown.replace(/[*_`]/g, "").trim()
                                                        : formatGlued(value.text, spec);
        setText(span, text);
        span.className = "tl-glue";
        span.title = "";
      } else {
        setText(span, key);
        span.className = "tl-glue tl-glue-pending";
        span.title = "computed when the chapter runs";
      }
    });
  }

  function numberCaptions(panel, survey) {
    survey.targets.forEach(function (t) {
      var host;
      if (t.where === "markdown") {
        host = renderedMarkdown(t.cell);
      } else {
        var children = t.cell.node.querySelectorAll(".jp-OutputArea-child");
        host = children[t.output] || null;
      }
      if (!host) {
        return;
      }
      if (t.where === "metadata") {
        t.element = captionFigure(panel, host, t);
        return;
      }
      var figures = Array.prototype.filter.call(host.querySelectorAll("figure"), function (f) {
        return !t.name || f.id === t.name;
      });
      var own = survey.targets.filter(function (other) { return other.cell === t.cell && other.where === t.where && other.output === t.output; });
      var figure = t.name ? figures[0] : figures[own.indexOf(t)];
      if (!figure) {
        return;
      }
      t.element = figure;
      var number = figure.querySelector("figcaption a[title^='Link to this']");
      if (number) {
        setText(number, t.number + ":");
      }
    });
  }

  function captionFigure(panel, host, t) {
    var caption = host.querySelector(":scope > .tl-caption");
    var text = t.caption;
    if (!caption) {
      caption = document.createElement("div");
      caption.className = "tl-caption";
      var number = document.createElement("span");
      number.className = "tl-caption-number";
      caption.appendChild(number);
      var body = document.createElement("span");
      body.className = "tl-caption-text";
      caption.appendChild(body);
      host.appendChild(caption);
      renderCaption(panel, body, text);
    }
    setText(caption.firstChild, t.number + ":");
    var image = host.querySelector("img");
    if (image && t.alt && image.alt !== t.alt) {
      image.alt = t.alt;
    }
    return caption;
  }

  function renderCaption(panel, body, text) {
    // the caption's MyST (math, references) by the notebook's own Markdown renderer, jupyterlab-myst's
    body.textContent = text;
    var rendermime = panel.content.rendermime;
    if (!rendermime) {
      return;
    }
    try {
      var renderer = rendermime.createRenderer("text/markdown");
      var model = { data: { "text/markdown": text }, metadata: {}, trusted: true, setData: function () {} };
      Promise.resolve(renderer.renderModel(model)).then(function () {
        body.textContent = "";
        body.appendChild(renderer.node);
      }).catch(function () {});
    } catch (error) {
      // the plain text stays
    }
  }

  function linkReferences(panel, survey) {
    var node = panel.content.node;
    // unresolved by jupyterlab-myst (targets in outputs or cell metadata)
    node.querySelectorAll("span[title='Cross Reference Not Found'], span[data-tl-ref]").forEach(function (span) {
      var label = span.dataset.tlRef || span.textContent.trim();
      var target = survey.byName[label];
      if (!target) {
        return;
      }
      span.dataset.tlRef = label;
      span.title = "";
      span.className = "tl-xref";
      var icon = span.querySelector("svg");
      if (icon) {
        icon.style.display = "none";
      }
      var textNode = Array.prototype.find.call(span.childNodes, function (n) { return n.nodeType === 3; });
      if (textNode && textNode.nodeValue !== target.number) {
        textNode.nodeValue = target.number;
      }
      if (!span.dataset.tlClick) {
        span.dataset.tlClick = "1";
        span.addEventListener("click", function () { reveal(survey.byName[label]); });
      }
    });
    // resolved by jupyterlab-myst (targets in Markdown cells), numbered as the book numbers them
    node.querySelectorAll("a.hover-link[href^='#']").forEach(function (link) {
      var target = survey.byName[decodeURIComponent(link.getAttribute("href").slice(1))];
      if (target) {
        setText(link, target.number);
      }
    });
  }

  function reveal(target) {
    if (target && target.element) {
      target.element.scrollIntoView({ block: "center" });
    }
  }

  function linkDocuments(app, panel) {
    // {doc}`02_dimensional`: the chapter's copy in the same folder
    var folder = (panel.context.path || "").split("/").slice(0, -1).join("/");
    panel.content.node.querySelectorAll("a.link[href*='/files/']").forEach(function (link) {
      if (link.dataset.tlDoc) {
        return;
      }
      var path = decodeURIComponent(new URL(link.href, window.location.href).pathname.split("/files/").pop());
      if (/\.[A-Za-z0-9]+$/.test(path)) {
        return;
      }
      var notebook = (folder && path.indexOf(folder + "/") !== 0 ? folder + "/" : "") + path + ".ipynb";
      link.dataset.tlDoc = notebook;
      link.addEventListener("click", function (event) {
        event.preventDefault();
        event.stopPropagation();
        app.commands.execute("docmanager:open", { path: notebook });
      }, true);
    });
  }

  function apply(app) {
    var shell = app.shell;
    var widgets = typeof shell.widgets === "function" ? shell.widgets("main") : [];
    for (var panel of widgets) {
      var notebook = panel && panel.content;
      if (!notebook || !notebook.model || !Array.isArray(notebook.widgets) || !panel.context) {
        continue;
      }
      try {
        var found = survey(panel);
        notebook.widgets.forEach(function (cell) { fillGlue(cell, found.glued); });
        numberCaptions(panel, found);
        linkReferences(panel, found);
        linkDocuments(app, panel);
      } catch (error) {
        console.warn("tetherlib-book:", error);
      }
    }
  }

  var STYLE = [
    ".tl-glue-pending { font-style: italic; opacity: 0.7; }",
    ".tl-xref { color: var(--jp-content-link-color); cursor: pointer; }",
    ".tl-caption { margin: 0.4em 0 0.2em; font-size: var(--jp-content-font-size1); }",
    ".tl-caption-number { font-weight: 600; margin-right: 0.3em; }",
    ".tl-caption-text .jp-RenderedMySTMarkdown, .tl-caption-text p { display: inline; padding: 0; margin: 0; }"
  ].join("\n");

  var plugin = {
    id: NAME + ":plugin",
    description: "The book's glued values, numbered tables and figures, captions and chapter links in JupyterLab.",
    autoStart: true,
    requires: [],
    activate: function (app) {
      var style = document.createElement("style");
      style.textContent = STYLE;
      document.head.appendChild(style);
      var pending = null;
      var observer = new MutationObserver(function (mutations) {
        // the explorer redraws its readouts at every step of a drag: nothing there to fill in
        var elsewhere = mutations.some(function (m) {
          var node = m.target.nodeType === 1 ? m.target : m.target.parentElement;
          return !(node && node.closest(".tetherlib-explorer"));
        });
        if (elsewhere && pending === null) {
          pending = setTimeout(function () {
            pending = null;
            apply(app);
          }, 150);
        }
      });
      observer.observe(document.body, { childList: true, subtree: true, characterData: true });
      window.tetherlibBook = { formatGlued: formatGlued, apply: function () { apply(app); } };
    }
  };

  var container = {
    internals: { formatGlued: formatGlued, directiveTargets: directiveTargets, chapterNumber: chapterNumber },  // tests
    init: function () {},
    get: function () {
      return Promise.resolve(function () {
        return { __esModule: true, default: [plugin] };
      });
    }
  };
  (window._JUPYTERLAB = window._JUPYTERLAB || {})[NAME] = container;
})();
