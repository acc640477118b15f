// Small drawing helpers: elements, probability bars, the room x location grid, the error box.

export function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null || v === false) continue;
    if (k === "class") node.className = v;
    else if (k === "text") node.textContent = v;
    else if (k.startsWith("on")) node.addEventListener(k.slice(2), v);
    else node.setAttribute(k, v === true ? "" : v);
  }
  for (const c of children.flat()) {
    if (c === undefined || c === null || c === false) continue;
    node.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return node;
}

export function pct(p) {
  if (p >= 0.995) return `${(100 * p).toFixed(0)}%`;
  if (p >= 0.001) return `${(100 * p).toFixed(1)}%`;
  return p > 0 ? "<0.1%" : "0%";
}

// A background for a probability: white (0) to the bar blue (1); the text on it black or white,
// whichever contrasts more (WCAG's relative luminance).
function rgb(p) {
  const a = Math.max(0, Math.min(1, p)) ** 0.6;
  return [255 + (37 - 255) * a, 255 + (99 - 255) * a, 255 + (235 - 255) * a].map(Math.round);
}

export function shade(p) {
  return `rgb(${rgb(p).join(", ")})`;
}

export function ink(p) {
  const [r, g, b] = rgb(p).map((c) => {
    const x = c / 255;
    return x <= 0.03928 ? x / 12.92 : ((x + 0.055) / 1.055) ** 2.4;
  });
  return 0.2126 * r + 0.7152 * g + 0.0722 * b < 0.179 ? "#fff" : "#000";
}

// Horizontal bars of the top k of {label, p}, largest first; the values list is the chart's text.
export function bars(items, { k = 10, title = "" } = {}) {
  const top = [...items].sort((a, b) => b.p - a.p).slice(0, k);
  const max = Math.max(1e-12, ...top.map((x) => x.p));
  return el("figure", { class: "bars" },
    title ? el("figcaption", { text: title }) : null,
    el("ol", { class: "bar-list" }, top.map((x) =>
      el("li", { class: "bar-row", "data-label": x.label, "data-p": x.p.toFixed(6) },
        el("span", { class: "bar-label", text: x.label }),
        el("span", { class: "bar-track", "aria-hidden": "true" },
          el("span", { class: "bar-fill", style: `width:${(100 * x.p / max).toFixed(2)}%` })),
        el("span", { class: "bar-value", text: pct(x.p) })))),
    items.length > k ? el("p", { class: "muted", text: `the top ${k} of ${items.length} values` }) : null);
}

// The joint over (room, location) as a grid: the most probable rooms as rows, locations as columns.
export function jointGrid(values, probs, { rows = 6, cols = 10, roles = ["room", "location"] } = {}) {
  const room = new Map(), loc = new Map(), cell = new Map();
  values.forEach(([r, l], i) => {
    room.set(r, (room.get(r) || 0) + probs[i]);
    loc.set(l, (loc.get(l) || 0) + probs[i]);
    cell.set(`${r}\u0000${l}`, probs[i]);
  });
  const top = (m, n) => [...m.entries()].sort((a, b) => b[1] - a[1]).slice(0, n).map((e) => e[0]);
  const rs = top(room, rows), ls = top(loc, cols);
  const max = Math.max(1e-12, ...rs.flatMap((r) => ls.map((l) => cell.get(`${r}\u0000${l}`) || 0)));
  return el("table", { class: "grid", id: "joint-grid" },
    el("caption", { text: `P(${roles.join(", ")}): the ${rs.length} most probable ${roles[0]} values x ${ls.length} ${roles[1]} values (shaded relative to the largest cell)` }),
    el("thead", {}, el("tr", {}, el("th", { scope: "col", text: `${roles[0]} \\ ${roles[1]}` }),
      ls.map((l) => el("th", { scope: "col", text: l })))),
    el("tbody", {}, rs.map((r) => el("tr", {}, el("th", { scope: "row", text: `${r} (${pct(room.get(r))})` }),
      ls.map((l) => {
        const p = cell.get(`${r}\u0000${l}`) || 0;
        return el("td", { style: `background:${shade(p / max)};color:${ink(p / max)}`, title: `${r} / ${l}: ${pct(p)}`,
                          text: p >= 0.005 ? pct(p) : "" });
      })))));
}

export function errorBox(e) {
  return el("p", { class: "error", role: "alert", text: e && e.message ? e.message : String(e) });
}

export function show(container, ...nodes) {
  container.replaceChildren(...nodes.flat().filter((n) => n));
}

export function debounce(fn, ms) {
  let t = null;
  return (...args) => {
    clearTimeout(t);
    t = setTimeout(() => fn(...args), ms);
  };
}
