// Force-displacement curve (uPlot), one series per observable, growing as points arrive.
import uPlot from './node_modules/uplot/dist/uPlot.esm.js';

const COLOURS = ['#c0392b', '#2167c7', '#1e8449', '#8e44ad', '#d68910', '#17202a'];

export class CurvePlot {
  constructor(container) {
    this.container = container;
    this.plot = null;
    this.observables = [];
    this.points = new Map(); // index -> CurvePoint (a restart overwrites from index 0)
    this.flip = false;
    this.resizeObserver = new ResizeObserver(() => this.resize());
    this.resizeObserver.observe(container);
  }

  reset(observables) {
    this.observables = observables.length ? observables : ['force'];
    this.points.clear();
    this.plot?.destroy();
    this.plot = null;
    this.container.innerHTML = '';
  }

  add(points) {
    for (const p of points) this.points.set(p.index, p);
  }

  get size() {
    return this.points.size;
  }

  // Rows in index order; loads pushing in -u are drawn as -u, -F so the curve rises.
  series() {
    const rows = [...this.points.values()].sort((a, b) => a.index - b.index);
    const last = rows[rows.length - 1];
    this.flip = last ? (last.displacement_m[0] ?? 0) < 0 : false;
    const s = this.flip ? -1 : 1;
    const x = rows.map((p) => s * (p.displacement_m[0] ?? NaN) * 1e3);
    const ys = this.observables.map((_, k) => rows.map((p) => s * (p.force_N[k] ?? NaN)));
    return [x, ...ys];
  }

  draw() {
    const data = this.series();
    const width = Math.max(280, this.container.clientWidth);
    if (!this.plot || this.plotFlip !== this.flip) {
      this.plot?.destroy();
      this.plotFlip = this.flip;
      const sign = this.flip ? '−' : '';
      const opts = {
        width,
        height: 300,
        scales: {
          x: { time: false, range: (u) => rangeOf(u.data[0]) },
          y: { range: (u) => rangeOf(u.data.slice(1).flat(), true) },
        },
        axes: [
          { label: `${sign}displacement (mm)`, stroke: '#333', grid: { stroke: '#e5e5e5' }, values: tickLabels },
          { label: `${sign}force (N)`, stroke: '#333', grid: { stroke: '#e5e5e5' }, size: 70, values: tickLabels },
        ],
        series: [
          { label: `${sign}u (mm)`, value: (u, v) => (v == null ? '–' : v.toPrecision(4)) },
          ...this.observables.map((name, k) => ({
            label: `${sign}${name} (N)`,
            stroke: COLOURS[k % COLOURS.length],
            width: 2,
            points: { show: false },
            value: (u, v) => (v == null ? '–' : v.toPrecision(4)),
          })),
        ],
        legend: { live: true },
      };
      this.container.innerHTML = '';
      this.plot = new uPlot(opts, data, this.container);
    } else {
      this.plot.setData(data);
    }
  }

  resize() {
    if (this.plot) this.plot.setSize({ width: Math.max(280, this.container.clientWidth), height: 300 });
  }
}

// As many decimals as the tick spacing needs (uPlot's default rounds small spans to 0).
function tickLabels(u, values) {
  const step = values.length > 1 ? Math.abs(values[1] - values[0]) : 1;
  const decimals = step > 0 ? Math.min(12, Math.max(0, -Math.floor(Math.log10(step) + 1e-9))) : 0;
  const big = values.some((v) => Math.abs(v) >= 1e5) || (step > 0 && step < 1e-4);
  return values.map((v) => (big ? v.toExponential(2) : v.toFixed(decimals)));
}

// Displacement need not grow monotonically (snap-back), so ranges come from the data, not its ends.
function rangeOf(values, includeZero = false) {
  let lo = Infinity, hi = -Infinity;
  for (const v of values) {
    if (v == null || Number.isNaN(v)) continue;
    if (v < lo) lo = v;
    if (v > hi) hi = v;
  }
  if (!Number.isFinite(lo)) return [0, 1];
  if (includeZero) {
    lo = Math.min(lo, 0);
    hi = Math.max(hi, 0);
  }
  if (hi === lo) return [lo - 1, hi + 1];
  const pad = 0.04 * (hi - lo);
  return [includeZero && lo === 0 ? 0 : lo - pad, hi + pad];
}
