import { h } from './dom.js';
export function mountIdentify(root) {
  root.append(h('h2', 'identify'));
  return { show() {} };
}
