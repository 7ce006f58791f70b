// coupling.js: an avatar's hand speed against its speech level, live.
//
// The side panel shows a person the point of the whole system: the hands
// move with the voice. Per avatar it keeps the last WINDOW_S seconds of two
// series on one clock: the figure's hand speed as rendered (m/s, sampled
// every frame) and the speech level the controller hears (dB, from
// telemetry). Both are resampled to STEP_S, smoothed over SMOOTH_S (as
// av_coupling.h does for `avatar eval coupling`) and compared by Pearson r.
// Pure computation: no DOM, so node's test runner checks it
// (tests/js/test_coupling.mjs); app.js draws it.

export const WINDOW_S = 10;
export const STEP_S = 0.1;
export const SMOOTH_S = 0.5;

export class Coupling {
  constructor() {
    this.speed = []; // [t (s), m/s]
    this.level = []; // [t (s), dB]
  }

  addSpeed(t, v) { push(this.speed, t, v); }
  addLevel(t, db) { push(this.level, t, db); }

  // Both series on a common grid ending at `now`: {t, speed, level}, each
  // step holding the latest sample at or before it (null before the first).
  grid(now) {
    const n = Math.round(WINDOW_S / STEP_S), out = { t: [], speed: [], level: [] };
    for (let k = n - 1; k >= 0; k--) {
      const t = now - k * STEP_S;
      out.t.push(t);
      out.speed.push(latest(this.speed, t));
      out.level.push(latest(this.level, t));
    }
    return out;
  }

  // Pearson r of the smoothed series over the steps where both exist
  // (null with fewer than 20 such steps, or when one is constant).
  r(now) {
    const g = this.grid(now), a = [], b = [];
    for (let i = 0; i < g.t.length; i++)
      if (g.speed[i] !== null && g.level[i] !== null) { a.push(g.speed[i]); b.push(g.level[i]); }
    if (a.length < 20) return null;
    const w = Math.max(1, Math.round(SMOOTH_S / STEP_S));
    return pearson(movingAverage(a, w), movingAverage(b, w));
  }
}

function push(series, t, v) {
  series.push([t, v]);
  while (series.length && series[0][0] < t - WINDOW_S - 1) series.shift();
}

function latest(series, t) {
  let v = null;
  for (const [ts, x] of series) { if (ts > t) break; v = x; }
  return v;
}

export function movingAverage(x, w) {
  const h = Math.floor(w / 2), out = [];
  for (let i = 0; i < x.length; i++) {
    const lo = Math.max(0, i - h), hi = Math.min(x.length - 1, i + (w - 1 - h));
    let s = 0;
    for (let k = lo; k <= hi; k++) s += x[k];
    out.push(s / (hi - lo + 1));
  }
  return out;
}

export function pearson(a, b) {
  const n = a.length;
  const ma = a.reduce((s, v) => s + v, 0) / n, mb = b.reduce((s, v) => s + v, 0) / n;
  let sab = 0, saa = 0, sbb = 0;
  for (let i = 0; i < n; i++) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) ** 2;
    sbb += (b[i] - mb) ** 2;
  }
  return saa > 0 && sbb > 0 ? sab / Math.sqrt(saa * sbb) : null;
}
