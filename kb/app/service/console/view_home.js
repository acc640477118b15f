// The home: rooms (boxes) holding their locations, shaded by P(the chosen object is there), the
// planner's doors between rooms and its search order as numbers on the places.

import { call, query } from "./api.js";
import { el, errorBox, ink, pct, shade, show } from "./draw.js";

const NS = "http://www.w3.org/2000/svg";
const W = 240, ROW = 18, SHOWN = 8, GAP = 20;

function svg(tag, attrs = {}, text) {
  const n = document.createElementNS(NS, tag);
  for (const [k, v] of Object.entries(attrs)) n.setAttribute(k, v);
  if (text !== undefined) n.textContent = text;
  return n;
}

export async function renderHome(main, [chosen]) {
  const object = el("input", { id: "home-object", type: "text", size: 16, value: chosen || "" });
  const at = el("input", { id: "home-at", type: "text", size: 26, placeholder: "now (or 2026-12-23T10:00:00Z)" });
  const out = el("div", { id: "home-out" });
  const draw = async () => {
    show(out, el("p", { class: "muted", text: "Asking..." }));
    try {
      if (!object.value.trim()) {
        const first = await call("/console/objects?limit=1");
        if (!first.objects.length) throw new Error("this KB knows no object yet");
        object.value = first.objects[0].object_id;
      }
      const h = await call(`/console/home${query({ object: object.value.trim(), at: at.value.trim() })}`);
      drawHome(out, h);
    } catch (e) {
      show(out, errorBox(e));
    }
  };
  show(main, el("h2", { text: "The home" }),
    el("form", { class: "row", onsubmit: (ev) => { ev.preventDefault(); draw(); } },
      el("label", { for: "home-object", text: "Object" }), object,
      el("label", { for: "home-at", text: "At" }), at, el("button", { type: "submit" }, "Show")),
    out);
  await draw();
}

function layout(rooms) {
  const cols = Math.max(1, Math.ceil(Math.sqrt(rooms.length)));
  const boxes = new Map();
  let y = 0;
  for (let i = 0; i < rooms.length; i += cols) {
    const row = rooms.slice(i, i + cols);
    const h = Math.max(...row.map((r) => 34 + ROW * Math.min(SHOWN, r.places.length) + (r.places.length > SHOWN ? ROW : 0)));
    row.forEach((r, j) => boxes.set(r.name, { x: j * (W + GAP), y, w: W, h }));
    y += h + GAP;
  }
  return { boxes, width: cols * (W + GAP) - GAP, height: y - GAP };
}

function drawHome(out, h) {
  const rooms = [...h.areas].sort((a, b) => a.name.localeCompare(b.name));
  const { boxes, width, height } = layout(rooms);
  const order = new Map((h.plan ? h.plan.order : []).map((s, i) => [s.place.join("\u0000"), i + 1]));
  const plan = svg("svg", { viewBox: `-4 -4 ${width + 8} ${height + 8}`, class: "plan", role: "img",
                            "aria-label": `the ${rooms.length} ${h.roles[0]} values shaded by P(object ${h.object_id} there)` });
  for (const d of h.doors) {
    const a = boxes.get(d.a), b = boxes.get(d.b);
    if (!a || !b) continue;
    plan.append(svg("line", { x1: a.x + a.w / 2, y1: a.y + a.h / 2, x2: b.x + b.w / 2, y2: b.y + b.h / 2, class: "door" }));
  }
  for (const r of rooms) {
    const b = boxes.get(r.name);
    const g = svg("g", { class: "room", "data-room": r.name, "data-p": r.probability.toFixed(6) });
    g.append(svg("rect", { x: b.x, y: b.y, width: b.w, height: b.h, rx: 6, fill: shade(r.probability * 0.35), class: "room-box" }));
    g.append(svg("text", { x: b.x + 8, y: b.y + 20, class: "room-name" }, `${r.name}  ${pct(r.probability)}`));
    r.places.slice(0, SHOWN).forEach((l, i) => {
      const y = b.y + 30 + i * ROW;
      const n = order.get(`${r.name}\u0000${l.name}`);
      const cell = svg("g", { class: "place", "data-location": l.name, "data-p": l.probability.toFixed(6) });
      cell.append(svg("rect", { x: b.x + 6, y, width: b.w - 12, height: ROW - 2, rx: 3, fill: shade(l.probability) }));
      cell.append(svg("text", { x: b.x + 12, y: y + 12, fill: ink(l.probability), class: "place-name" },
        `${n ? `${n}. ` : ""}${l.name}  ${pct(l.probability)}`));
      cell.append(svg("title", {}, `${r.name} / ${l.name}: ${pct(l.probability)}${l.seen ? `, seen there ${l.seen} times` : ""}${n ? `, searched ${n}.` : ""}`));
      g.append(cell);
    });
    if (r.places.length > SHOWN) {
      g.append(svg("text", { x: b.x + 12, y: b.y + 30 + SHOWN * ROW + 12, class: "more" }, `+${r.places.length - SHOWN} more`));
    }
    plan.append(g);
  }
  const side = h.plan
    ? el("section", { class: "order", "aria-labelledby": "order-h" }, el("h3", { id: "order-h", text: "Search order" }),
        h.plan.order.length
          ? el("p", { text: `expected travel until found: ${h.plan.expected_cost.toFixed(1)} (the planner's costs)`
                            + (h.plan.outside_home > 1e-9 ? `; P(elsewhere, not a place of this home) = ${pct(h.plan.outside_home)}` : "") })
          : el("p", { class: "warn", text: h.plan.note || "no place of the planner's home has any probability" }),
        el("ol", { id: "search-order" }, h.plan.order.slice(0, 15).map((s) =>
          el("li", { text: `${s.place.join(" / ")} (${pct(s.probability)})` }))))
    : el("p", { class: "muted", text: "The planner's home does not name this schema's places: no search order (no doors known)." });
  show(out, el("p", { class: "answered", text: `Object ${h.object_id}${h.at ? ` at ${h.at}` : " now"}; places from the KB's observations`
                                               + (h.home ? ` and ${h.home}` : "") }),
    el("div", { class: "home" }, el("figure", { class: "plan-box" }, plan), side));
}
