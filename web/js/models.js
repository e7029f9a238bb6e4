import { h } from './dom.js';
export function mountModels(root) {
  root.append(h('h2', 'models'));
  return { show() {} };
}
