"""The explorer widget in a blank page, without a built book: for the worker tests and the benchmark.

:func:`open_explorer` loads ``tetherlib/explorer.js`` (the widget's ES module) from a blob URL, as
anywidget does in JupyterLab, into a page of a running playwright browser, and renders the widget
with a stand-in for the widget's model: the traitlets of a :func:`tetherlib.explorer.explore` view
(:func:`widget_state`), ``model.set`` firing ``change:<trait>`` as Backbone does.  The module's exports
are left in ``window.explorerModule``, the widget's root in ``window.explorerRoot``.
"""

import json

from tetherlib import explorer

RENDER = """async ([source, state]) => {
  const url = URL.createObjectURL(new Blob([source], { type: "text/javascript" }));
  const module = await import(url);
  const listeners = {};
  const model = {
    get: name => state[name],
    set: (name, value) => {
      const changed = JSON.stringify(state[name]) !== JSON.stringify(value);
      state[name] = value;
      if (changed) for (const callback of listeners["change:" + name] || []) callback();
    },
    on: (event, callback) => { (listeners[event] = listeners[event] || []).push(callback); },
    save_changes: () => {},
  };
  const host = document.createElement("div");
  document.body.append(host);
  module.default.render({ model, el: host });
  window.explorerModule = module;
  window.explorerRoot = host.querySelector(".tetherlib-explorer");
  await new Promise(resolve => {
    const wait = () => (window.explorerRoot.tetherlibLastMap ? resolve() : setTimeout(wait, 10));
    wait();
  });
}"""


def widget_state(**options):
    """The traitlets a page receives for ``explorer.explore(**options)`` (``log_points`` 4 unless given), as JSON."""
    options.setdefault("log_points", 4)
    state = explorer.explore(**options).get_state()
    state.pop("_esm", None)
    return json.loads(json.dumps(state, allow_nan=False, default=list))


def open_explorer(page, state):
    """Render the explorer in ``page`` (at about:blank) with the model ``state``; returns when its first map is drawn."""
    page.goto("about:blank")
    page.evaluate(RENDER, [explorer.ESM.read_text(encoding="utf-8"), state])
