// charts.js — uPlot line and bar charts sized to their container, colour-blind-safe
// series colours distinguished also by dash pattern (legible in grey).
import uPlot from 'uplot';

export const PALETTE = ['#000000', '#0072b2', '#d55e00', '#009e73', '#cc79a7', '#e69f00', '#56b4e9', '#7f7f7f'];
const DASHES = [[], [6, 3], [2, 2], [8, 3, 2, 3], [1, 3], [10, 4], [4, 4], [3, 6]];

export function lineChart(el, { title, x, series, xLabel, yLabel, height = 260, bars = false, points = false }) {
  el.replaceChildren();
  const width = Math.max(320, Math.min(el.clientWidth || el.parentElement?.clientWidth || 760, 1100));
  const opts = {
    title, width, height,
    scales: { x: { time: false } },
    axes: [{ label: xLabel }, { label: yLabel, size: 60 }],
    series: [{ label: xLabel }, ...series.map((s, i) => ({
      label: s.label,
      stroke: s.color || PALETTE[i % PALETTE.length],
      width: s.width || (i === 0 ? 2 : 1.4),
      dash: s.dash || DASHES[i % DASHES.length],
      show: s.show !== false,
      points: { show: points || s.points || false, size: 7 },
      ...(bars || s.bars ? { paths: uPlot.paths.bars({ size: [0.8 / series.length, 60], align: 0 }), fill: (s.color || PALETTE[i % PALETTE.length]) + '99', dash: [] } : {}),
    }))],
    legend: { live: true },
  };
  const data = [x, ...series.map((s) => s.values)];
  const u = new uPlot(opts, data, el);
  el.dataset.series = String(series.length);
  u.root.setAttribute('role', 'img');
  u.root.setAttribute('aria-label', `${title}: ${series.map((s) => s.label).join(', ')} against ${xLabel}`);
  return u;
}
