// Objects: the known objects (filtered, paged; the predicted place filled in once drawn) and one
// object's page (its history as a timeline and table, its place distributions now or at a time).

import { call, query } from "./api.js";
import { bars, debounce, el, errorBox, jointGrid, pct, show } from "./draw.js";

const PAGE = 50;
const state = { q: "", cls: "", offset: 0 };

function placeText(place) {
  return Object.entries(place || {}).filter(([k, v]) => k !== "probability" && v).map(([, v]) => v).join(" / ") || "?";
}

export async function renderObjects(main) {
  const filter = el("input", { id: "filter", type: "search", value: state.q, placeholder: "id, class or place words" });
  const classes = el("select", { id: "class-filter" }, el("option", { value: "", text: "every class" }));
  const table = el("div", { id: "object-table" }, el("p", { class: "muted", text: "Loading objects..." }));
  const pager = el("div", { class: "pager" });
  show(main, el("h2", { text: "Objects" }),
    el("form", { class: "row", role: "search", onsubmit: (ev) => ev.preventDefault() },
      el("label", { for: "filter", text: "Filter" }), filter,
      el("label", { for: "class-filter", text: "Class" }), classes),
    table, pager);
  let classesShown = false;

  async function load() {
    let page;
    try {
      page = await call(`/console/objects${query({ q: state.q, class: state.cls, offset: state.offset, limit: PAGE })}`);
    } catch (e) {
      show(table, errorBox(e));
      return;
    }
    if (!classesShown) {
      for (const c of page.classes) classes.append(el("option", { value: c, text: c, selected: c === state.cls }));
      classesShown = true;
    }
    drawTable(table, page);
    drawPager(pager, page, load);
    performance.mark("objects-drawn");
    fillPredicted(table, page.objects.map((o) => o.object_id));
  }
  filter.addEventListener("input", debounce(() => { state.q = filter.value; state.offset = 0; load(); }, 120));
  classes.addEventListener("change", () => { state.cls = classes.value; state.offset = 0; load(); });
  await load();
}

function drawTable(container, page) {
  if (!page.objects.length) {
    show(container, el("p", { class: "muted", text: "No known object fits the filter." }));
    return;
  }
  show(container, el("table", { class: "objects" },
    el("caption", { text: `${page.total} known object${page.total === 1 ? "" : "s"}` }),
    el("thead", {}, el("tr", {}, ["object", "class", "sightings", "last seen", "last seen at", "predicted place now"]
      .map((h) => el("th", { scope: "col", text: h })))),
    el("tbody", {}, page.objects.map((o) => el("tr", { "data-object": o.object_id },
      el("td", {}, el("a", { href: `#object/${encodeURIComponent(o.object_id)}`, text: o.object_id })),
      el("td", { text: o.class }),
      el("td", { class: "num", text: o.observations }),
      el("td", { text: o.last_seen || "untimed" }),
      el("td", { text: placeText(o.place) }),
      el("td", { class: "predicted", text: "..." }))))));
}

function drawPager(container, page, load) {
  const last = Math.min(page.offset + PAGE, page.total);
  show(container,
    el("button", { type: "button", disabled: page.offset === 0,
                   onclick: () => { state.offset = Math.max(0, state.offset - PAGE); load(); } }, "Previous"),
    el("span", { class: "muted", text: page.total ? ` ${page.offset + 1}-${last} of ${page.total} ` : "" }),
    el("button", { type: "button", disabled: last >= page.total,
                   onclick: () => { state.offset += PAGE; load(); } }, "Next"));
}

async function fillPredicted(container, ids) {
  if (!ids.length) return;
  let out;
  try {
    out = await call(`/console/predicted${query({ ids: ids.join(",") })}`);
  } catch (e) {
    for (const td of container.querySelectorAll("td.predicted")) td.textContent = "-";
    container.append(errorBox(e));
    return;
  }
  for (const row of container.querySelectorAll("tr[data-object]")) {
    const p = out.places[row.dataset.object];
    row.querySelector("td.predicted").textContent = p ? `${placeText(p)} (${pct(p.probability)})` : "-";
  }
  performance.mark("predicted-drawn");
}

// ---- one object ------------------------------------------------------------------------------------

export async function renderObject(main, [id], context) {
  const head = el("div", {}, el("p", { class: "muted", text: "Loading..." }));
  const placeBox = el("section", { "aria-labelledby": "place-h" });
  show(main, el("p", {}, el("a", { href: "#objects", text: "all objects" })), el("h2", { text: `Object ${id}` }),
    head, placeBox);
  let hist;
  try {
    hist = await call(`/console/objects/${encodeURIComponent(id)}`);
  } catch (e) {
    show(head, errorBox(e));
    return;
  }
  const status = await context.loadStatus();
  const roles = status.place_roles;
  show(head, timeline(hist.observations, roles));
  const at = el("input", { id: "at", type: "text", placeholder: "now (or 2026-12-23T10:00:00Z)", size: 26 });
  const out = el("div", { id: "place" });
  const ask = async () => {
    show(out, el("p", { class: "muted", text: "Asking..." }));
    try {
      const when = at.value.trim();
      const d = await call("/ask", { method: "POST", json: { object: id, target: roles, top_k: null, ...(when ? { at: when } : {}) } });
      drawPlace(out, d, id, await context.loadReasoners());
    } catch (e) {
      show(out, errorBox(e));
    }
  };
  show(placeBox, el("h3", { id: "place-h", text: "Where it is" }),
    el("form", { class: "row", onsubmit: (ev) => { ev.preventDefault(); ask(); } },
      el("label", { for: "at", text: "At" }), at, el("button", { type: "submit" }, "Ask"),
      el("button", { type: "button", onclick: () => { at.value = ""; ask(); } }, "Now")),
    out);
  main.append(el("details", { open: hist.observations.length <= 30 },
    el("summary", { text: `history: ${hist.observations.length} observation${hist.observations.length === 1 ? "" : "s"}` }),
    historyTable(hist.observations, roles)));
  await ask();
}

function drawPlace(container, d, id, reasoners) {
  const name = d.reasoner.split("+").pop();
  const m = reasoners.find((r) => r.name === name);
  const model = m ? `${m.name} ${m.version}, ${m.stored ? "its model stored in the KB folder" : "trained on the KB when first asked"}` : name;
  const label = (v) => (Array.isArray(v) ? v.join(" / ") : v);
  const charts = [bars(d.values.map((v, i) => ({ label: label(v), p: d.probabilities[i] })), { k: 8, title: `P(${d.roles.join(", ")})` })];
  if (d.roles.length === 2) {
    const outer = new Map();
    d.values.forEach((v, i) => outer.set(v[0], (outer.get(v[0]) || 0) + d.probabilities[i]));
    charts.unshift(bars([...outer].map(([v, p]) => ({ label: v, p })), { k: 6, title: `P(${d.roles[0]})` }));
  }
  const conflicts = Object.entries(d.conflicts || {});
  show(container,
    el("p", { class: "answered" }, `At ${d.at || "now"} (last seen ${d.last_seen || "never, with a time"}), answered by `,
      el("strong", { text: d.reasoner }), ` · ${model}`),
    d.note ? el("p", { class: "warn", text: d.note }) : null,
    el("div", { class: "charts" }, charts, d.roles.length === 2 ? jointGrid(d.values, d.probabilities, { roles: d.roles }) : null),
    conflicts.length ? el("p", { class: "warn", text: `Conflicting reports: ${conflicts.map(([r, v]) => `${r}: ${v.join(" vs ")}`).join("; ")}` }) : null,
    el("p", {}, el("a", { href: `#home/${encodeURIComponent(id)}`, text: "see it on the home's plan" })));
}

function pick(props, roles) {
  return Object.fromEntries(roles.map((r) => [r, (props[r] || []).join(",")]));
}

function timeline(observations, roles) {
  const times = observations.map((o) => (o.time ? Date.parse(o.time) : NaN));
  const timed = times.filter((t) => !Number.isNaN(t));
  if (!timed.length) return el("p", { class: "muted", text: `${observations.length} untimed observations` });
  const lo = Math.min(...timed), hi = Math.max(...timed), span = Math.max(hi - lo, 1);
  const ns = "http://www.w3.org/2000/svg";
  const svg = document.createElementNS(ns, "svg");
  svg.setAttribute("viewBox", "0 0 800 70");
  svg.setAttribute("class", "timeline");
  svg.setAttribute("role", "img");
  svg.setAttribute("aria-label", `${observations.length} sightings from ${new Date(lo).toISOString()} to ${new Date(hi).toISOString()}`);
  const line = document.createElementNS(ns, "line");
  Object.entries({ x1: 20, x2: 780, y1: 35, y2: 35, class: "axis" }).forEach(([k, v]) => line.setAttribute(k, v));
  svg.append(line);
  observations.forEach((o, i) => {
    if (Number.isNaN(times[i])) return;
    const c = document.createElementNS(ns, "circle");
    const x = 20 + 760 * (hi === lo ? 0.5 : (times[i] - lo) / span);
    Object.entries({ cx: x.toFixed(1), cy: 35, r: 6, class: "sighting" }).forEach(([k, v]) => c.setAttribute(k, v));
    const t = document.createElementNS(ns, "title");
    t.textContent = `${o.time}: ${placeText(pick(o.properties, roles))}`;
    c.append(t);
    svg.append(c);
  });
  for (const [x, text, anchor] of [[20, new Date(lo).toISOString(), "start"], [780, new Date(hi).toISOString(), "end"]]) {
    const label = document.createElementNS(ns, "text");
    Object.entries({ x, y: 62, "text-anchor": anchor, class: "tick" }).forEach(([k, v]) => label.setAttribute(k, v));
    label.textContent = text.replace(".000Z", "Z");
    svg.append(label);
  }
  return el("figure", { class: "timeline-box" }, svg, el("figcaption", { text: "sightings over time" }));
}

function historyTable(observations, roles) {
  let previous = {};
  return el("table", { class: "history" },
    el("caption", { text: `history: ${observations.length} observation${observations.length === 1 ? "" : "s"}, oldest first` }),
    el("thead", {}, el("tr", {}, ["time", "source", roles.join(" / "), "what changed"].map((h) => el("th", { scope: "col", text: h })))),
    el("tbody", {}, observations.map((o) => {
      const props = o.properties;
      const changed = Object.entries(props).filter(([r, v]) => !roles.includes(r)
        && JSON.stringify(previous[r]) !== JSON.stringify(v)).map(([r, v]) => `${r}=${v.join(",")}`);
      previous = props;
      return el("tr", {}, el("td", { text: o.time || "untimed" }), el("td", { text: o.source || "" }),
        el("td", { text: placeText(pick(props, roles)) }),
        el("td", { class: "changed", text: changed.join(" ") }));
    })));
}
