// Loaded on widget pages after embed-amd.js (the order of nb_ipywidgets_js in _config.yml). All four widget
// scripts are deferred: the browser shows the page's text first and runs them, in order, once the HTML is
// parsed. This one asks require.js for the widget manager and for anywidget's module at once, so that they
// are fetched and evaluated while the page is still loading (images, fonts, MathJax); the manager renders
// the widgets on the page's `load` event (embed-amd.js) and finds both ready, so the explorer draws its
// first map right after `load`.
(function () {
  if (!window.requirejs) return;
  window.requirejs(["@jupyter-widgets/html-manager", "anywidget"], function () {}, function (error) {
    console.warn("widget modules not preloaded (they load on the page's load event instead)", error);
  });
})();
