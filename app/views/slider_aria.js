// Slider handles announce the value the slider shows: the body of a Bokeh CustomJS callback, run once when the
// document is ready (app/views/page_hooks.py, install_page_hooks; no arguments).
//
// noUiSlider, which draws Bokeh's sliders, writes a handle's aria-valuenow with one decimal and its aria-valuetext
// with two, so a screen reader announced E_ex = 0.0115 as "0.0" or "0.01". Here every slider view, those on the
// page and those built later (a tab's view is built when the tab is first opened), writes both again after
// noUiSlider does, at each update: aria-valuetext as the slider's own label shows the value (its format, e.g.
// "0.0115"), aria-valuenow as the number it is, rounded to the decimals of its step (0.9, not 0.9000).

const EVENT = "update.slosh-aria"  // a namespace of our own: noUiSlider's own aria listener stays, and runs first
const PATCHED = Symbol.for("slosh-aria")

function decimals(step) {
  const [mantissa, exponent] = String(step).split("e")
  const fraction = (mantissa.split(".")[1] ?? "").length
  return Math.max(0, fraction - Number(exponent ?? 0))
}

function announce(view) {
  const slider = view._noUiSlider
  if (slider == null)
    return
  slider.off(EVENT)
  slider.on(EVENT, (_values, _handle, unencoded) => {  // binding an update listener also runs it at once
    const digits = decimals(view.model.step)
    slider.target.querySelectorAll(".noUi-handle").forEach((handle, i) => {
      handle.setAttribute("aria-valuenow", String(Number(unencoded[i].toFixed(digits))))
      handle.setAttribute("aria-valuetext", String(view.pretty(unencoded[i])))
    })
  })
}

const SliderView = Bokeh.Models.get("Slider").prototype.default_view
if (!SliderView.prototype[PATCHED]) {
  const render = SliderView.prototype.render
  SliderView.prototype.render = function () {
    render.call(this)
    announce(this)
  }
  SliderView.prototype[PATCHED] = true
}
for (const doc of Bokeh.documents) {
  for (const model of doc._all_models.values()) {
    if (model.type == "Slider") {
      const view = Bokeh.index.find_one(model)
      if (view != null)
        announce(view)
    }
  }
}
