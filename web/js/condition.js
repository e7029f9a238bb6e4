// condition.js — an editor of the four governing parameters: a slider (arrow keys step it)
// and a number box for each, kept in step; onChange fires as the user moves them.
import { h, nextId, fmt } from './dom.js';
import { GOVERNING } from './state.js';

export function conditionEditor(legendText, cond, onChange) {
  const fs = h('fieldset.condition', h('legend', legendText));
  const inputs = {};
  let current = { ...cond };
  for (const g of GOVERNING) {
    const rid = nextId('rng'), nid = nextId('num');
    const range = h('input', { type: 'range', id: rid, min: String(g.min), max: String(g.max), step: String(g.step),
      value: String(current[g.key] ?? g.min), 'aria-describedby': nid });
    const num = h('input', { type: 'number', id: nid, step: 'any', value: String(current[g.key] ?? g.min),
      'aria-label': `${g.label}, exact value` });
    range.addEventListener('input', () => { num.value = range.value; current[g.key] = +range.value; onChange && onChange({ ...current }, 'input'); });
    range.addEventListener('change', () => { onChange && onChange({ ...current }, 'change'); });
    num.addEventListener('change', () => {
      if (num.value === '' || !Number.isFinite(+num.value)) return;
      current[g.key] = +num.value; widen(range, +num.value); range.value = num.value;
      onChange && onChange({ ...current }, 'change');
    });
    inputs[g.key] = { range, num };
    fs.appendChild(h('div.slider', h('label', { for: rid }, g.label), range, num));
  }
  function widen(range, v) {
    if (v < +range.min) range.min = String(v);
    if (v > +range.max) range.max = String(v);
  }
  return {
    el: fs,
    get: () => ({ ...current }),
    set(c, { silent = true } = {}) {
      current = { ...current, ...c };
      for (const g of GOVERNING) if (c[g.key] !== undefined) {
        const { range, num } = inputs[g.key];
        widen(range, c[g.key]); range.value = String(c[g.key]); num.value = String(c[g.key]);
      }
      if (!silent && onChange) onChange({ ...current }, 'change');
    },
    summary: () => GOVERNING.map((g) => `${g.short} ${fmt(current[g.key])}`).join(', '),
  };
}
