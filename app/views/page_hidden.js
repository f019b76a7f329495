// The live run pauses when the browser page is hidden (another browser tab, a minimized window, a locked screen):
// the body of a Bokeh CustomJS callback, run once when the document is ready (app/views/page_hooks.py,
// install_page_hooks; no arguments).
//
// Nobody watches a hidden page, and a live run would keep a worker computing for it. On the page's
// visibilitychange to hidden this clicks the live view's hidden pause button (found by its CSS class, as the view
// is built only when its tab is first opened); the run then stays paused until Play, as after a click on Pause.

const PAUSE_ON_HIDE = "pause-on-hide"

document.addEventListener("visibilitychange", () => {
  if (document.visibilityState != "hidden")
    return
  for (const doc of Bokeh.documents) {
    for (const model of doc._all_models.values()) {
      if (model.css_classes?.includes(PAUSE_ON_HIDE))
        Bokeh.index.find_one(model)?.click()
    }
  }
})
