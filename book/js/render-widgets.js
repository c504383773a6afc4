// Loaded on widget pages after embed-amd.js (the order of nb_ipywidgets_js in _config.yml). All four widget
// scripts are deferred: the browser shows the page's text first and runs them, in order, once the HTML is
// parsed. embed-amd.js would render the widgets only on the page's `load` event, after every font, image
// and MathJax file; this script renders them as soon as the widget manager's module is evaluated, from
// the page's saved widget state, as embed-amd.js's renderWidgets does (@jupyter-widgets/html-manager's
// HTMLManager and requireLoader, its public API). It takes the state script out of embed-amd.js's reach in
// the same step as it reads it (its type gains "; rendered"), so the widgets are rendered once; if anything
// fails before a widget is shown, the state is handed back and embed-amd.js renders it on `load` as before.
(function () {
  var STATE = "application/vnd.jupyter.widget-state+json", VIEW = "application/vnd.jupyter.widget-view+json";
  if (!window.requirejs) return;
  window.requirejs(["@jupyter-widgets/html-manager", "@jupyter-widgets/html-manager/dist/libembed-amd"],
    function (widgets, embed) {
      var scripts = Array.prototype.slice.call(document.querySelectorAll('script[type="' + STATE + '"]'));
      if (!scripts.length || document.readyState === "complete") return;   // rendered on `load` already
      scripts.forEach(function (script) {
        var state = JSON.parse(script.innerHTML);
        script.type = STATE + "; rendered";
        var manager = new widgets.HTMLManager({ loader: embed.requireLoader });
        manager.set_state(state).then(function (models) {
          var views = document.querySelectorAll('script[type="' + VIEW + '"]');
          return Promise.all(Array.prototype.map.call(views, function (view) {
            var id = JSON.parse(view.innerHTML).model_id;
            var model = models.find(function (m) { return m.model_id === id; });
            if (!model || !view.parentElement) return null;
            var before = view.previousElementSibling;
            if (before && before.tagName === "IMG" && before.classList.contains("jupyter-widget")) before.remove();
            var area = document.createElement("div");
            area.className = "widget-subarea";
            view.parentElement.insertBefore(area, view);
            return manager.create_view(model).then(function (created) { return manager.display_view(created, area); });
          }));
        }).catch(function (error) {
          console.warn("widgets not rendered early; they render on the page's load event", error);
          document.querySelectorAll(".widget-subarea").forEach(function (area) { if (!area.firstChild) area.remove(); });
          script.type = STATE;
          if (document.readyState === "complete") embed.renderWidgets();
        });
      });
    },
    function (error) { console.warn("widget modules not loaded early; the widgets render on the page's load event", error); });
})();
