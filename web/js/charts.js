// charts.js — uPlot line and bar charts sized to their container, colour-blind-safe
// series colours distinguished also by dash pattern (legible in grey).
import uPlot from 'uplot';

export const PALETTE = ['#000000', '#0072b2', '#d55e00', '#009e73', '#cc79a7', '#e69f00', '#56b4e9', '#7f7f7f'];
const DASHES = [[], [6, 3], [2, 2], [8, 3, 2, 3], [1, 3], [10, 4], [4, 4], [3, 6]];

/** Options of an x axis that counts things (versions, conditions, evaluations): ticks only at
 * whole numbers, and a single point centred in [x − 1, x + 1] rather than on fractions. */
function countingX() {
  return {
    scale: { time: false, range: (u, lo, hi) => (lo === hi ? [lo - 1, hi + 1] : [lo - (hi - lo) * 0.04, hi + (hi - lo) * 0.04]) },
    axis: { incrs: [1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 1e4, 2e4, 5e4, 1e5, 2e5, 5e5, 1e6],
      values: (u, splits) => splits.map((v) => (Number.isInteger(v) ? String(v) : '')) },
  };
}

export function lineChart(el, { title, x, series, xLabel, yLabel, height = 260, bars = false, points = false, integerX = false }) {
  el.replaceChildren();
  const width = Math.max(320, Math.min(el.clientWidth || el.parentElement?.clientWidth || 760, 1100));
  const opts = {
    title, width, height,
    scales: { x: integerX ? countingX().scale : { time: false } },
    axes: [{ label: xLabel, ...(integerX ? countingX().axis : {}) }, { label: yLabel, size: 60 }],
    series: [{ label: xLabel }, ...series.map((s, i) => ({
      label: s.label,
      stroke: s.color || PALETTE[i % PALETTE.length],
      width: s.width || (i === 0 ? 2 : 1.4),
      dash: s.dash || DASHES[i % DASHES.length],
      show: s.show !== false,
      points: { show: points || s.points || false, size: 7 },
      // bars: s.bars may give { size (fraction of the x step), align (-1 left of x, 0 centred, 1 right) }
      ...(bars || s.bars ? { paths: uPlot.paths.bars({ size: [s.bars?.size ?? 0.8 / series.length, 60], align: s.bars?.align ?? 0 }),
        fill: (s.color || PALETTE[i % PALETTE.length]) + '99', dash: [] } : {}),
    }))],
    legend: { live: true },
  };
  const data = [x, ...series.map((s) => s.values)];
  const u = new uPlot(opts, data, el);
  el.dataset.series = String(series.length);
  el.uplot = u; // for the browser tests: u.valToPos maps data to the canvas
  u.root.setAttribute('role', 'img');
  u.root.setAttribute('aria-label', `${title}: ${series.map((s) => s.label).join(', ')} against ${xLabel}`);
  return u;
}
