// Force-displacement curve (uPlot), one series per observable, growing as points arrive.
import uPlot from './node_modules/uplot/dist/uPlot.esm.js';

const COLOURS = ['#c0392b', '#2167c7', '#1e8449', '#8e44ad', '#d68910', '#17202a'];

// One plot per drive: observables whose displacement is the same region and component share
// a plot, drawn against that displacement and labelled with it (a tearing test's z force
// against the supports' z, its x force against their x).
export class CurvePlot {
  constructor(container) {
    this.container = container;
    this.groups = []; // [{key, label, members: [observable index], plot, flip, el}]
    this.observables = [];
    this.points = new Map(); // index -> CurvePoint (a restart overwrites from index 0)
    this.resizeObserver = new ResizeObserver(() => this.resize());
    this.resizeObserver.observe(container);
  }

  // observables: names, in the curve's order; definitions: the case's outputs.observables
  // (for each, its displacement's region and component), when known.
  reset(observables, definitions = this.definitions ?? []) {
    this.observables = observables.length ? observables : ['force'];
    this.definitions = definitions;
    this.points.clear();
    for (const g of this.groups) g.plot?.destroy();
    this.container.innerHTML = '';
    const byKey = new Map();
    this.groups = [];
    this.observables.forEach((name, k) => {
      const d = definitions[k]?.displacement;
      const key = d ? `${d.region} u_${d.component}` : 'displacement';
      let g = byKey.get(key);
      if (!g) {
        g = { key, label: d ? `${d.region} u${d.component}` : 'displacement', members: [], plot: null, flip: false, el: document.createElement('div') };
        g.el.className = 'curve-group';
        g.el.dataset.drive = key;
        this.container.appendChild(g.el);
        byKey.set(key, g);
        this.groups.push(g);
      }
      g.members.push(k);
    });
  }

  add(points) {
    for (const p of points) this.points.set(p.index, p);
  }

  get size() {
    return this.points.size;
  }

  // The groups whose signs are flipped, as "right_support uz" names.
  get flipped() {
    return this.groups.filter((g) => g.flip).map((g) => g.label);
  }

  // One group's rows in index order; a load pushing in -u is drawn as -u, -F so it rises.
  series(rows, g) {
    const driver = g.members[0];
    const last = rows[rows.length - 1];
    g.flip = last ? (last.displacement_m[driver] ?? 0) < 0 : false;
    const s = g.flip ? -1 : 1;
    const x = rows.map((p) => s * (p.displacement_m[driver] ?? NaN) * 1e3);
    const ys = g.members.map((k) => rows.map((p) => s * (p.force_N[k] ?? NaN)));
    return [x, ...ys];
  }

  draw() {
    const rows = [...this.points.values()].sort((a, b) => a.index - b.index);
    const width = Math.max(280, this.container.clientWidth);
    const height = this.groups.length > 1 ? 220 : 300;
    for (const g of this.groups) {
      const data = this.series(rows, g);
      if (g.plot && g.plotFlip === g.flip) {
        g.plot.setData(data);
        continue;
      }
      g.plot?.destroy();
      g.plotFlip = g.flip;
      const sign = g.flip ? '−' : '';
      const opts = {
        width,
        height,
        scales: {
          x: { time: false, range: (u) => rangeOf(u.data[0]) },
          y: { range: (u) => rangeOf(u.data.slice(1).flat(), true) },
        },
        axes: [
          { label: `${sign}${g.label} (mm), the drive of ${g.members.map((k) => this.observables[k]).join(', ')}`, stroke: '#333', grid: { stroke: '#e5e5e5' }, values: tickLabels },
          { label: `${sign}force (N)`, stroke: '#333', grid: { stroke: '#e5e5e5' }, size: 70, values: tickLabels },
        ],
        series: [
          { label: `${sign}${g.label} (mm)`, value: (u, v) => (v == null ? '–' : v.toPrecision(4)) },
          ...g.members.map((k) => ({
            label: `${sign}${this.observables[k]} (N)`,
            stroke: COLOURS[k % COLOURS.length],
            width: 2,
            points: { show: false },
            value: (u, v) => (v == null ? '–' : v.toPrecision(4)),
          })),
        ],
        legend: { live: true },
      };
      g.el.innerHTML = '';
      g.plot = new uPlot(opts, data, g.el);
    }
  }

  resize() {
    const height = this.groups.length > 1 ? 220 : 300;
    for (const g of this.groups) g.plot?.setSize({ width: Math.max(280, this.container.clientWidth), height });
  }
}

// The decimals that write a tick step exactly (0.25 -> 2, 0.1 -> 1, 5 -> 0), at most 12.
export function stepDecimals(step) {
  if (!(step > 0)) return 0;
  for (let d = 0; d < 12; ++d) {
    const scaled = step * 10 ** d;
    if (Math.abs(scaled - Math.round(scaled)) < 1e-6 * Math.max(1, scaled)) return d;
  }
  return 12;
}

// As many decimals as the tick step needs to be written exactly: ticks every 0.25 read
// 0.00, 0.25, 0.50, 0.75 (uPlot's default, and one decimal per decade, round them).
export function tickLabels(u, values) {
  const step = values.length > 1 ? Math.abs(values[1] - values[0]) : 1;
  const decimals = stepDecimals(step);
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
