// dom.js — tiny helpers to build accessible markup without a framework.

/** h('tag.class#id', {attrs, on: {click}}, ...children) */
export function h(spec, attrs, ...children) {
  const m = /^([a-z0-9]+)?((?:[.#][\w-]+)*)$/i.exec(spec);
  const el = document.createElement((m && m[1]) || 'div');
  if (m && m[2]) for (const part of m[2].match(/[.#][\w-]+/g)) {
    if (part[0] === '.') el.classList.add(part.slice(1)); else el.id = part.slice(1);
  }
  if (attrs && (typeof attrs !== 'object' || attrs instanceof Node || Array.isArray(attrs))) {
    children.unshift(attrs); attrs = null;
  }
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === undefined || v === null || v === false) continue;
    if (k === 'on') for (const [ev, fn] of Object.entries(v)) el.addEventListener(ev, fn);
    else if (k === 'text') el.textContent = v;
    else if (k === 'class') el.className = v;
    else if (k === 'dataset') Object.assign(el.dataset, v);
    else if (k in el && typeof v !== 'string') el[k] = v;
    else el.setAttribute(k, v === true ? '' : v);
  }
  for (const c of children.flat(Infinity)) {
    if (c === null || c === undefined || c === false) continue;
    el.appendChild(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return el;
}

const SVGNS = 'http://www.w3.org/2000/svg';
export function s(tag, attrs, ...children) {
  const el = document.createElementNS(SVGNS, tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === undefined || v === null) continue;
    if (k === 'on') for (const [ev, fn] of Object.entries(v)) el.addEventListener(ev, fn);
    else if (k === 'text') el.textContent = v;
    else el.setAttribute(k, v);
  }
  for (const c of children.flat(Infinity)) if (c) el.appendChild(c instanceof Node ? c : document.createTextNode(String(c)));
  return el;
}

let uid = 0;
export const nextId = (p = 'f') => `${p}-${++uid}`;

/** A labelled <select>; options: [[value, text], ...] */
export function selectField(label, options, { value, onChange, id, name } = {}) {
  const sid = id || nextId('sel');
  const sel = h('select', { id: sid, name: name || sid });
  for (const [v, t] of options) sel.appendChild(h('option', { value: String(v), text: t }));
  if (value !== undefined) sel.value = String(value);
  if (onChange) sel.addEventListener('change', () => onChange(sel.value));
  const lab = h('label', { for: sid }, label);
  return { el: h('div.field', lab, sel), select: sel };
}

export function numberField(label, value, { step = 'any', min, max, id, onChange } = {}) {
  const iid = id || nextId('num');
  const input = h('input', { type: 'number', id: iid, name: iid, step: String(step), value: String(value) });
  if (min !== undefined) input.min = String(min);
  if (max !== undefined) input.max = String(max);
  if (onChange) input.addEventListener('change', () => onChange(+input.value));
  return { el: h('div.field', h('label', { for: iid }, label), input), input };
}

export function fmt(x, digits = 4) {
  if (x === null || x === undefined || Number.isNaN(x)) return '—';
  if (typeof x !== 'number') return String(x);
  if (x !== 0 && (Math.abs(x) < 1e-3 || Math.abs(x) >= 1e5)) return x.toExponential(digits - 1);
  return String(+x.toPrecision(digits));
}

export function table(headers, rows, { caption, numeric = [] } = {}) {
  const t = h('table');
  if (caption) t.appendChild(h('caption.visually-hidden', caption));
  t.appendChild(h('thead', h('tr', headers.map((x, i) => h(numeric.includes(i) ? 'th.num' : 'th', { scope: 'col' }, x)))));
  const tb = h('tbody');
  for (const r of rows) {
    const tr = r instanceof Node ? r : h('tr', r.map((c, i) => h(numeric.includes(i) ? 'td.num' : 'td', c instanceof Node ? c : fmt(c))));
    tb.appendChild(tr);
  }
  t.appendChild(tb);
  return h('div.scroll', t);
}

export function debounce(fn, ms) {
  let t;
  return (...a) => { clearTimeout(t); t = setTimeout(() => fn(...a), ms); };
}
