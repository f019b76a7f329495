// The tank view's renderer: the body of a Bokeh CustomJS callback (its arguments: `args` in app/views/tank.py).
//
// It draws the free surface eta = sum_n q_n psi_n of one sample of the history in three figures: the tank in 3D
// (an orthographic projection; drag to turn it, double-click to turn it back), the top view of eta over the disc,
// and the unrolled wall eta(a, theta, t) over the last forcing periods. The mode shapes psi_n come from the server
// (`basis`, once per grid and model); the coordinates q_n are the history's own columns. In recompute mode the
// sample is the scrubber's; in run-live mode the shown time follows the newest piece one piece behind, at the rate
// the pieces arrive. What is drawn is written into the figures' sources in place (no message to the server), once
// per animation frame whatever triggered it. `basis.tank_state.frames` counts the frames drawn,
// `draw_ms` the milliseconds spent forming them (BokehJS's update of the sources included, its paint not).
//
// All three are rasters of RGBA pixels, coloured here by the colour mapper's palette and range (the top view's
// colour bar shows them), so that BokehJS only copies each image when it paints.
//
// Units: lengths in tank diameters d (radius A = 1/2); theta from the excitation axis X, counter-clockwise seen
// from above; the 3D figure's ranges are its frame in pixels.

const A = 0.5
const SCRUBBER = "tank-scrubber"
const AMBIENT = 0.65  // the share of the surface's light that does not depend on its slope (the rest: a light from
                      // the viewer's upper left); a level surface keeps the colour scale's own colours
const DEFER_MS = 150  // after a new run, the tank waits this long so that the page's other plots paint first
const VIEW = {azimuth: -1.25, elevation: 0.8}
const S = basis.tank_state ??= {...VIEW, frames: 0, draw_ms: 0, queued: false, geometry: null, view: null, play: null, drawn: -1, redraw: false}
const now = performance.now()

const live = () => Boolean(settings.data.live?.[0])

function scrubber() {  // the player's model, found once by its CSS class (a Panel widget is no CustomJS argument)
  if (S.player == null || S.player.document == null)
    S.player = [...history.document._all_models.values()].find(m => m.css_classes?.includes(SCRUBBER)) ?? null
  return S.player
}

function last_at_or_before(t, time) {
  let lo = 0, hi = t.length - 1
  if (time <= t[0]) return 0
  while (lo < hi) {
    const mid = (lo + hi + 1) >> 1
    if (t[mid] <= time) lo = mid; else hi = mid - 1
  }
  return lo
}

function nearest(t, time) {
  const i = last_at_or_before(t, time)
  return i + 1 < t.length && t[i + 1] - time < time - t[i] ? i + 1 : i
}

// the shapes and the nodes' buffers, built once per grid and model ------------------------------------------------
function geometry() {
  const d = basis.data
  if (d.names == null || d.names.length === 0 || d.names[0].length === 0) return null
  const names = d.names[0], r = d.r[0], theta = d.theta[0]
  const K = names.length, NR = r.length, NT = theta.length, n = NR * NT
  const cos = Float64Array.from(theta, Math.cos), sin = Float64Array.from(theta, Math.sin)
  // the top view: pixels of the raster, each interpolated between its four nearest nodes of the polar grid
  const raster = top.data.image[0], [RY, RX] = raster.shape, corner = new Int32Array(4 * RX * RY), weight = new Float64Array(4 * RX * RY)
  for (let a = 0; a < RY; a++)
    for (let c = 0; c < RX; c++) {
      const p = a * RX + c, x = -A + (c + 0.5) * 2 * A / RX, y = -A + (a + 0.5) * 2 * A / RY, rp = Math.hypot(x, y)
      if (rp > A) { corner[4 * p] = -1; continue }
      const u = rp / r[NR - 1] * (NR - 1), i = Math.min(Math.floor(u), NR - 2), fi = u - i
      const v = (Math.atan2(y, x) + 2 * Math.PI) % (2 * Math.PI) / (2 * Math.PI) * NT, j = Math.floor(v) % NT, fj = v - Math.floor(v)
      const jn = (j + 1) % NT
      corner.set([i * NT + j, (i + 1) * NT + j, i * NT + jn, (i + 1) * NT + jn], 4 * p)
      weight.set([(1 - fi) * (1 - fj), fi * (1 - fj), (1 - fi) * fj, fi * fj], 4 * p)
    }
  const buffer = () => new Float64Array(n)
  return {names, r, theta, K, NR, NT, corner, weight, cos, sin, surface: d.surface[0], wall: d.wall[0], eta: buffer(),
          q: new Float64Array(K), sx: buffer(), sy: buffer(), sz: buffer(), tone: buffer(), light: buffer()}
}

// the projection, the light and the tank's outline, built once per view ------------------------------------------
function projection(g) {
  const ca = Math.cos(S.azimuth), sa = Math.sin(S.azimuth), ce = Math.cos(S.elevation), se = Math.sin(S.elevation)
  const frame = Bokeh.index.find_one(fig3d)?.frame.bbox
  const W = frame?.width || fig3d.x_range.end, H = frame?.height || fig3d.y_range.end  // pixels of the frame
  const kx = fig3d.x_range.end / W, ky = fig3d.y_range.end / H  // range units per pixel
  const depth = settings.data.depth[0], rim = Math.max(1.05 * settings.data.limit[0] + 0.02, 0.1)
  const low = -A * se - depth * ce, high = A * se + rim * ce
  const scale = 0.94 * Math.min(W / (2 * A), H / (high - low)), cx = W / 2, cy = H / 2 - scale * (high + low) / 2
  const px = (x, y) => kx * (cx + scale * (-x * sa + y * ca))
  const py = (x, y, z) => ky * (cy + scale * (-(x * ca + y * sa) * se + z * ce))
  const toward = (x, y, z) => (x * ca + y * sa) * ce + z * se  // distance towards the viewer (the z-buffer's depth)
  // the light comes from the viewer's upper left: L = (-0.4 right + 0.6 up + 0.7 towards the viewer), normalised
  const [lr, lu, lv] = [-0.4 / 1.0050, 0.6 / 1.0050, 0.7 / 1.0050]
  const light = [-lr * sa - lu * ca * se + lv * ca * ce, lr * ca - lu * sa * se + lv * sa * ce, lu * ce + lv * se]
  const arc = (from, to, count) => Array.from({length: count}, (_, k) => from + (to - from) * k / (count - 1))
  const front = arc(S.azimuth - Math.PI / 2, S.azimuth + Math.PI / 2, 49)
  const back = arc(S.azimuth + Math.PI / 2, S.azimuth + 3 * Math.PI / 2, 49)
  const ring = (radius, angles, z) => [Float64Array.from(angles, a => px(radius * Math.cos(a), radius * Math.sin(a))),
                                      Float64Array.from(angles, a => py(radius * Math.cos(a), radius * Math.sin(a), z))]
  const full = arc(0, 2 * Math.PI, 97)
  const [bx0, by0] = ring(A, back, -depth), [bx1, by1] = ring(A, back, rim)
  const back_wall = [Float64Array.of(...bx0, ...[...bx1].reverse()), Float64Array.of(...by0, ...[...by1].reverse())]
  let baffle = [new Float64Array(0), new Float64Array(0)], baffle_lines = []
  const b_in = settings.data.baffle_inner?.[0], b_z = -settings.data.baffle_depth?.[0]
  if (Number.isFinite(b_in) && Number.isFinite(b_z)) {
    const [ox, oy] = ring(A, full, b_z), [ix, iy] = ring(b_in, [...full].reverse(), b_z)
    baffle = [Float64Array.of(...ox, ...ix), Float64Array.of(...oy, ...iy)]
    baffle_lines = [[ox, oy], [ix, iy]]
  }
  const axis = [Float64Array.of(px(-A, 0), px(A, 0)), Float64Array.of(py(-A, 0, -depth), py(A, 0, -depth))]
  const bottom = ring(A, front, -depth), rim_line = ring(A, full, rim)
  const side = a => [Float64Array.of(px(A * Math.cos(a), A * Math.sin(a)), px(A * Math.cos(a), A * Math.sin(a))),
                     Float64Array.of(py(A * Math.cos(a), A * Math.sin(a), -depth), py(A * Math.cos(a), A * Math.sin(a), rim))]
  Object.assign(under.data, {xs: [back_wall[0], baffle[0]], ys: [back_wall[1], baffle[1]], color: ["#e4e9ef", "#7d7d7d"],
                             alpha: [1.0, 0.9]})
  const lines = [axis, ...baffle_lines]
  Object.assign(under_lines.data, {xs: lines.map(l => l[0]), ys: lines.map(l => l[1]),
                                   color: ["#9aa5b1", ...baffle_lines.map(() => "#4d4d4d")]})
  const edges = [bottom, side(front[0]), side(front[front.length - 1]), rim_line]
  Object.assign(over.data, {xs: edges.map(l => l[0]), ys: edges.map(l => l[1])})
  for (const source of [under, under_lines, over]) source.change.emit()
  const pixels = shaded.data.image[0], [RH, RW] = pixels.shape, palette = palette_rgb()
  return {px, py, toward, light, front, depth, pixels, RW, RH, fx: RW / fig3d.x_range.end, fy: RH / fig3d.y_range.end,
          zbuffer: new Float32Array(RW * RH), palette, colour: colour_of(palette)}
}

function palette_rgb() {  // the colour mapper's palette as [r, g, b] rows (hex colours, as app/views/tank.py gives them)
  return mapper.palette.map(c => typeof c === "number" ? [c >>> 24, (c >>> 16) & 255, (c >>> 8) & 255]
                                                       : [1, 3, 5].map(k => parseInt(c.slice(k, k + 2), 16)))
}

function colour_of(palette) {  // eta -> an opaque RGBA pixel, as the colour mapper (and so the colour bar) maps it
  const packed = Uint32Array.from(palette, ([r, g, b]) => 0xff000000 | b << 16 | g << 8 | r), N = packed.length
  const low = mapper.low, per = N / (mapper.high - mapper.low)
  return eta => packed[Math.min(Math.max(Math.floor((eta - low) * per), 0), N - 1)]
}

function wall_at(g, angle) {  // eta(a, angle) by linear interpolation of the wall's nodes
  const u = ((angle % (2 * Math.PI)) + 2 * Math.PI) % (2 * Math.PI) / (2 * Math.PI) * g.NT
  const j = Math.floor(u) % g.NT, f = u - Math.floor(u), base = (g.NR - 1) * g.NT
  return (1 - f) * g.eta[base + j] + f * g.eta[base + (j + 1) % g.NT]
}

// the 3D surface as a raster ----------------------------------------------------------------------------------
function nodes(g, v) {  // each node's place on the raster (pixels), depth, colour (palette position) and light
  const {NR, NT, r, cos, sin, eta, sx, sy, sz, tone, light} = g, [Lx, Ly, Lz] = v.light
  const low = mapper.low, span = mapper.high - mapper.low, N = v.palette.length, flat = AMBIENT + (1 - AMBIENT) * Lz
  const centre = [0, 0]  // the slope at the centre: the first ring's mean of (eta - eta_0) (cos, sin) / (r_1 / 2)
  for (let j = 0; j < NT; j++)
    for (const [c, f] of [[0, cos[j]], [1, sin[j]]]) centre[c] += 2 * (eta[NT + j] - eta[0]) * f / (NT * r[1])
  for (let i = 0; i < NR; i++) {
    const up = Math.min(i + 1, NR - 1), down = Math.max(i - 1, 0), dr = r[up] - r[down]
    for (let j = 0; j < NT; j++) {
      const p = i * NT + j, x = r[i] * cos[j], y = r[i] * sin[j]
      sx[p] = v.fx * v.px(x, y); sy[p] = v.fy * v.py(x, y, eta[p]); sz[p] = v.toward(x, y, eta[p])
      tone[p] = Math.min(Math.max((eta[p] - low) / span * N, 0), N - 1e-9)
      // the slope from differences along the grid: radial and azimuthal; at the centre, from the first ring
      let ex = centre[0], ey = centre[1]
      if (i > 0) {
        const e_r = (eta[up * NT + j] - eta[down * NT + j]) / dr
        const e_t = (eta[p - j + (j + 1) % NT] - eta[p - j + (j + NT - 1) % NT]) / (2 * r[i] * (g.theta[1] - g.theta[0]))
        ex = cos[j] * e_r - sin[j] * e_t; ey = sin[j] * e_r + cos[j] * e_t
      }
      light[p] = (AMBIENT + (1 - AMBIENT) * Math.max(0, (-ex * Lx - ey * Ly + Lz) / Math.hypot(ex, ey, 1))) / flat
    }
  }
}

function triangle(g, v, a, b, c) {  // fill triangle a, b, c (node indices) where it is nearer than what is drawn
  const {sx, sy, sz, tone, light} = g, {pixels, zbuffer, palette, RW, RH} = v
  const ax = sx[a], ay = sy[a], bx = sx[b], by = sy[b], cx = sx[c], cy = sy[c]
  const area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
  if (Math.abs(area) < 1e-9) return
  const x0 = Math.max(0, Math.floor(Math.min(ax, bx, cx))), x1 = Math.min(RW - 1, Math.ceil(Math.max(ax, bx, cx)))
  const y0 = Math.max(0, Math.floor(Math.min(ay, by, cy))), y1 = Math.min(RH - 1, Math.ceil(Math.max(ay, by, cy)))
  // barycentric weights of a and b, linear in the pixel's centre (X, Y): w = w0 + wx X + wy Y
  const ia = 1 / area, eps = -1e-6
  const ax_ = (by - cy) * ia, ay_ = (cx - bx) * ia, a0 = (bx * cy - cx * by) * ia
  const bx_ = (cy - ay) * ia, by_ = (ax - cx) * ia, b0 = (cx * ay - ax * cy) * ia
  const za = sz[a], zb = sz[b], zc = sz[c], ta = tone[a], tb = tone[b], tc = tone[c], la = light[a], lb = light[b], lc = light[c]
  for (let Y = y0; Y <= y1; Y++) {
    const yc = Y + 0.5, row = Y * RW
    for (let X = x0; X <= x1; X++) {
      const xc = X + 0.5, wa = a0 + ax_ * xc + ay_ * yc, wb = b0 + bx_ * xc + by_ * yc, wc = 1 - wa - wb
      if (wa < eps || wb < eps || wc < eps) continue
      const z = wa * za + wb * zb + wc * zc, k = row + X
      if (z <= zbuffer[k]) continue
      zbuffer[k] = z
      const rgb = palette[Math.min(Math.max(Math.floor(wa * ta + wb * tb + wc * tc), 0), palette.length - 1)]
      const l = wa * la + wb * lb + wc * lc
      pixels[k] = 0xff000000 | Math.min(255, rgb[2] * l) << 16 | Math.min(255, rgb[1] * l) << 8 | Math.min(255, rgb[0] * l)
    }
  }
}

function shade(g, v) {  // the surface's raster: two triangles per grid cell, the nearest one at each pixel
  const {NR, NT} = g
  v.pixels.fill(0)
  v.zbuffer.fill(-Infinity)
  nodes(g, v)
  for (let i = 0; i + 1 < NR; i++)
    for (let j = 0; j < NT; j++) {
      const jn = (j + 1) % NT, p00 = i * NT + j, p10 = p00 + NT, p01 = i * NT + jn, p11 = p01 + NT
      triangle(g, v, p00, p10, p11)
      triangle(g, v, p00, p11, p01)
    }
}

// one frame ---------------------------------------------------------------------------------------------------
function draw(g, v, index, columns, t) {
  const start = performance.now()
  const {K, NR, NT, surface, eta, q} = g, n = NR * NT
  for (let k = 0; k < K; k++) q[k] = columns[k][index]
  for (let p = 0; p < n; p++) {
    let s = 0
    for (let k = 0; k < K; k++) s += q[k] * surface[k * n + p]
    eta[p] = s
  }
  const raster = top.data.image[0], {corner, weight} = g, colour = v.colour
  for (let p = 0; p < raster.length; p++) {
    const q4 = 4 * p
    raster[p] = corner[q4] < 0 ? 0 : colour(weight[q4] * eta[corner[q4]] + weight[q4 + 1] * eta[corner[q4 + 1]] +
                                            weight[q4 + 2] * eta[corner[q4 + 2]] + weight[q4 + 3] * eta[corner[q4 + 3]])
  }
  shade(g, v)
  // the wall: the surface's edge on top, the liquid seen through its front half
  const edge = Array.from({length: NT + 1}, (_, j) => (NR - 1) * NT + j % NT)
  Object.assign(trace.data, {xs: [Float64Array.from(edge, p => g.sx[p] / v.fx)], ys: [Float64Array.from(edge, p => g.sy[p] / v.fy)]})
  const liquid_x = [], liquid_y = []
  for (const a of v.front) { liquid_x.push(v.px(A * Math.cos(a), A * Math.sin(a))); liquid_y.push(v.py(A * Math.cos(a), A * Math.sin(a), wall_at(g, a))) }
  for (const a of [...v.front].reverse()) { liquid_x.push(v.px(A * Math.cos(a), A * Math.sin(a))); liquid_y.push(v.py(A * Math.cos(a), A * Math.sin(a), -v.depth)) }
  Object.assign(liquid.data, {xs: [Float64Array.from(liquid_x)], ys: [Float64Array.from(liquid_y)]})
  // the crest's direction in the top view: the wall's first azimuthal harmonic
  let c1 = 0, s1 = 0
  for (let j = 0; j < NT; j++) { c1 += eta[(NR - 1) * NT + j] * g.cos[j]; s1 += eta[(NR - 1) * NT + j] * g.sin[j] }
  const crest_angle = Math.atan2(s1, c1), shown = Math.hypot(c1, s1) > 1e-9
  Object.assign(crest.data, {xs: [shown ? Float64Array.of(0, 0.58 * Math.cos(crest_angle)) : new Float64Array(0)],
                             ys: [shown ? Float64Array.of(0, 0.58 * Math.sin(crest_angle)) : new Float64Array(0)]})
  // the unrolled wall: rows of equal time steps over the window ending now (row 0 at the bottom)
  const image_data = image.data.image[0], [rows, width] = image_data.shape, span = settings.data.window[0], wall = g.wall
  if (width === NT) {
    for (let row = 0; row < rows; row++) {
      const time = t[index] - span + (row + 0.5) * span / rows
      const k_row = time < t[0] ? -1 : nearest(t, time)
      for (let j = 0; j < NT; j++) {
        let s = 0
        if (k_row >= 0) for (let k = 0; k < K; k++) s += columns[k][k_row] * wall[k * NT + j]
        image_data[row * NT + j] = k_row >= 0 ? colour(s) : 0
      }
    }
  }
  label.data.text[0] = `t = ${t[index].toFixed(1)}${live() ? " (live)" : ""}`
  for (const source of [top, shaded, liquid, trace, crest, image, label]) source.change.emit()
  S.frames += 1
  S.drawn = index
  S.drawn_t = t[index]
  S.draw_ms += performance.now() - start
}

function advance(time) {  // move the live playback on; return whether to keep animating
  const P = S.play
  if (P == null) return false
  const lag = P.end - P.shown, target = Math.max(P.span, 1e-9)
  const rate = P.rate * Math.min(2, Math.max(0.5, lag / target))
  P.shown = Math.min(P.end, P.shown + (time - P.last) * rate)
  if (P.end - P.shown > 4 * target) P.shown = P.end - target  // far behind (the tab was hidden): catch up
  P.last = time
  return P.shown < P.end || time - P.at < 250
}

function arrived(time) {  // a new piece (or a new history) came in
  const t = history.data.t
  if (!live() || t == null || t.length === 0) { S.play = null; return }
  const end = t[t.length - 1], P = S.play
  if (P == null || end < P.end) {
    S.play = {shown: t[0], end, at: time, last: time, rate: 0, span: end - t[0]}
    return
  }
  const span = end - P.end, interval = time - P.at
  if (span > 0 && interval > 0) {
    P.rate = P.rate > 0 ? 0.7 * P.rate + 0.3 * span / interval : span / interval
    P.span = span
  }
  P.end = end; P.at = time
}

function frame(time) {
  S.queued = false
  const t = history.data.t
  if (S.geometry == null) { S.geometry = geometry(); S.view = null }
  const g = S.geometry
  if (g == null || t == null || t.length === 0) return
  const columns = g.names.map(name => history.data[name])
  if (columns.some(c => c == null || c.length !== t.length)) return
  if (S.view == null) { S.view = projection(g); S.drawn = -1 }
  let index, going = false
  if (live() && S.awaiting) return  // the frame drawn last is not painted yet: the paint calls this again
  if (live()) {
    const view = Bokeh.index.find_one(fig3d)
    going = S.play != null && advance(time) && view != null && view.el.offsetParent != null
    index = S.play == null ? t.length - 1 : last_at_or_before(t, S.play.shown)
  } else {
    index = Math.min(Math.max(scrubber()?.value ?? t.length - 1, 0), t.length - 1)
  }
  const drawing = index !== S.drawn || t[index] !== S.drawn_t || S.redraw  // a live piece may shift the rows
  if (drawing) { S.redraw = false; draw(g, S.view, index, columns, t) }
  if (going && drawing) after_paint(); else if (going) request()
}

function request() {
  if (!S.queued) { S.queued = true; requestAnimationFrame(frame) }
}

// BokehJS paints a changed figure in the animation frame after the change: a live frame drawn in the same animation
// frame as that paint, before it, would replace the painted one unseen. So the next live frame is drawn once the 3D
// figure has painted this one, and it is painted in the next animation frame (one frame drawn per paint).
function after_paint() {
  const view = Bokeh.index.find_one(fig3d)
  if (view == null) return request()
  if (S.listening !== view) {
    S.listening = view
    view.repainted.connect(() => {
      if (S.awaiting) { S.awaiting = false; setTimeout(() => frame(performance.now()), 0) }
    })
  }
  S.awaiting = true
}

// what triggered this call ------------------------------------------------------------------------------------
if (cb_obj === basis) {
  S.geometry = null
} else if (cb_obj === settings) {
  S.view = null
} else if (cb_obj === history) {
  arrived(now)
  if (!live()) {  // a new recomputed run: let the time histories and portraits paint first, then draw the tank
    S.redraw = true
    clearTimeout(S.deferred)
    S.deferred = setTimeout(request, DEFER_MS)
  }
} else if (cb_obj?.event_name === "panstart") {
  S.turn = {azimuth: S.azimuth, elevation: S.elevation}
} else if (cb_obj?.event_name === "pan" && S.turn != null) {
  S.azimuth = S.turn.azimuth - 0.01 * cb_obj.delta_x
  S.elevation = Math.min(1.45, Math.max(0.12, S.turn.elevation + 0.01 * cb_obj.delta_y))
  S.view = null
} else if (cb_obj?.event_name === "doubletap") {
  Object.assign(S, VIEW)
  S.view = null
}
if (!(cb_obj === history && !live())) request()
