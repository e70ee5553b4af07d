// h(tag, attrs, ...children): a DOM element; "on..." attributes become event listeners,
// null and undefined children are skipped.
export function h(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k.startsWith("on")) node.addEventListener(k.slice(2), v);
    else node.setAttribute(k, v);
  }
  node.append(...children.filter((c) => c !== null && c !== undefined));
  return node;
}

// Re-render `box` with `render()` without losing a keyboard user's place. The control that had
// the focus (or, when it was disabled meanwhile and the focus fell to the body, the one whose
// data-focus key is `wanted`) gets it back by its data-focus key; if it is gone or disabled
// now, the nearest item of the new list that can take it (an [tabindex] item) does.
export async function keepingFocus(box, wanted, render) {
  const active = document.activeElement;
  const inside = active && box.contains(active);
  const key = inside ? active.dataset.focus : active === document.body ? wanted : null;
  const item = inside ? active.closest("[data-focus-item]")?.dataset.focusItem : wanted?.split(":")[1];
  await render();
  if (!key || (document.activeElement !== document.body && !box.contains(document.activeElement))) return;
  const same = box.querySelector(`[data-focus="${CSS.escape(key)}"]`);
  if (same && !same.disabled) return same.focus();
  const li = item && box.querySelector(`[data-focus-item="${CSS.escape(item)}"]`);
  const next = li && ([...li.querySelectorAll("button")].find((b) => !b.disabled) || li);
  next?.focus();
}

export const $ = (sel) => document.querySelector(sel);

// One of the page's status lines (an element with role="status"): its text, red when `error`.
export function status(sel, text, error = false) {
  $(sel).textContent = text;
  $(sel).classList.toggle("error", error);
}
