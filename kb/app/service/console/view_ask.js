// Ask and find: role=value pairs or words (read by the service's language adapter, which says how it
// read them), answered by /ask as bars (top k) or, for room x location, as a grid; /find lists the
// known objects that fit, with where to look.

import { call } from "./api.js";
import { bars, el, errorBox, jointGrid, pct, show } from "./draw.js";

const JOINT = "places";
let inflight = null;

// "class=cup color=red,blue" -> {class: "cup", color: ["red", "blue"]}; null when the text is words.
export function pairsOf(text) {
  if (!text.includes("=")) return null;
  const known = {};
  for (const part of text.trim().split(/\s+/)) {
    const i = part.indexOf("=");
    if (i <= 0) throw new Error(`cannot read ${JSON.stringify(part)}: write role=value pairs (class=cup color=red)`);
    const role = part.slice(0, i), values = part.slice(i + 1).split(",").filter((v) => v);
    known[role] = [...(Array.isArray(known[role]) ? known[role] : known[role] ? [known[role]] : []), ...values];
    if (known[role].length === 1) known[role] = known[role][0];
  }
  return known;
}

export async function renderAsk(main, [initial], context) {
  let roles = [], places = [];
  try {
    const status = await context.loadStatus();
    roles = status.roles;
    places = status.place_roles;
  } catch (e) { /* the box still works; the error shows when it asks */ }
  const finest = places[places.length - 1] || roles[roles.length - 1] || "location";
  const input = el("input", { id: "ask-input", type: "text", size: 48, autocomplete: "off", spellcheck: "false",
                              placeholder: "where is the red cup  |  class=cup material=glass", value: initial || "" });
  const target = el("select", { id: "ask-target" },
    el("option", { value: "", text: `from the words (or ${finest})` }),
    places.length > 1 ? el("option", { value: JOINT, text: places.join(" x ") }) : null,
    roles.map((r) => el("option", { value: r, text: r })));
  const topk = el("select", { id: "ask-k" }, [5, 10, 20, 50].map((k) => el("option", { value: k, text: k, selected: k === 10 })));
  const out = el("div", { id: "ask-out", "aria-live": "polite" });
  const found = el("div", { id: "find-out" });
  const form = el("form", { class: "row", onsubmit: (ev) => { ev.preventDefault(); find(input.value, found); } },
    el("label", { for: "ask-input", text: "Ask" }), input,
    el("label", { for: "ask-target", text: "Target" }), target,
    el("label", { for: "ask-k", text: "Top" }), topk,
    el("button", { type: "submit" }, "Find known objects"));
  show(main, el("h2", { text: "Ask and find" }),
    el("p", { class: "muted", text: "Type role=value pairs or words; the answer is drawn as you type. Enter finds the known objects that fit." }),
    form, out, found);
  const run = () => ask(input.value, target.value === JOINT ? places : target.value || finest, Number(topk.value), out, places);
  input.addEventListener("input", () => { window.__lastInput = performance.now(); setTimeout(run, 30); });
  target.addEventListener("change", run);
  topk.addEventListener("change", run);
  if (input.value) run();
  input.focus();
}

async function ask(text, target, k, out, places) {
  text = text.trim();
  if (inflight) inflight.abort();
  if (!text) {
    show(out);
    return;
  }
  const controller = new AbortController();
  inflight = controller;
  let body;
  try {
    const known = pairsOf(text);
    body = known ? { known, target } : { command: text };
  } catch (e) {
    show(out, errorBox(e));
    return;
  }
  try {
    const d = await call("/ask", { method: "POST", json: { ...body, top_k: null }, signal: controller.signal });
    if (controller.signal.aborted) return;
    drawAnswer(out, d, body, k, places);
  } catch (e) {
    if (e.name === "AbortError") return;
    show(out, errorBox(e));
  }
  window.__askDrawn = { at: performance.now(), text };
  performance.mark("ask-drawn");
}

function readAs(d, body) {
  if (!d.parsed) {
    return `known ${Object.entries(body.known).map(([r, v]) => `${r}=${[].concat(v).join(",")}`).join(" ")}`
      + ` -> ${[].concat(body.target).join(" x ")}`;
  }
  const known = Object.entries(d.parsed.known || {}).map(([r, v]) => `${r}=${[].concat(v).join(",")}`).join(" ");
  const extra = Object.entries(d.parsed).filter(([key]) => key !== "known" && key !== "targets")
    .map(([key, v]) => `${key}: ${JSON.stringify(v)}`).join("; ");
  return `read as: ${known || "(nothing known)"} -> ${(d.parsed.targets || d.roles).join(" x ")}${extra ? ` (${extra})` : ""}`;
}

function drawAnswer(out, d, body, k, places) {
  const joint = d.roles.length === 2 && places.length === 2 && d.roles.every((r, i) => r === places[i]);
  const label = (v) => (Array.isArray(v) ? v.join(" / ") : v);
  const items = d.values.map((v, i) => ({ label: label(v), p: d.probabilities[i] }));
  show(out,
    el("p", { class: "read-as", id: "read-as", text: readAs(d, body) }),
    el("p", { class: "answered", text: `answered by ${d.reasoner}` }),
    el("div", { class: "charts" }, bars(items, { k, title: `P(${d.roles.join(", ")})` }),
      joint ? jointGrid(d.values, d.probabilities, { roles: d.roles }) : null));
}

async function find(text, container) {
  text = text.trim();
  if (!text) return;
  show(container, el("p", { class: "muted", text: "Finding..." }));
  let r;
  try {
    const known = pairsOf(text);
    r = await call("/find", { method: "POST", json: { description: known || text, top_k: 20 } });
  } catch (e) {
    show(container, errorBox(e));
    return;
  }
  if (!r.objects.length) {
    show(container, el("p", { class: "muted", text: `No known object fits this at ${r.at}.` }));
    return;
  }
  show(container, el("table", { class: "found" },
    el("caption", { text: `Known objects that fit, at ${r.at}` }),
    el("thead", {}, el("tr", {}, ["object", "P(fits)", "where to look", "P(there)", "last seen"].map((h) => el("th", { scope: "col", text: h })))),
    el("tbody", {}, r.objects.map((o) => el("tr", {},
      el("td", {}, el("a", { href: `#object/${encodeURIComponent(o.object_id)}`, text: o.object_id })),
      el("td", { class: "num", text: pct(o.probability) }),
      el("td", {}, el("a", { href: `#home/${encodeURIComponent(o.object_id)}`, text: Object.values(o.place).join(" / ") })),
      el("td", { class: "num", text: pct(o.place_probability) }),
      el("td", { text: o.last_seen }))))));
}
