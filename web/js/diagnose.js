import { h } from './dom.js';
export function mountDiagnose(root) {
  root.append(h('h2', 'diagnose'));
  return { show() {} };
}
