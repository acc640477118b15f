// Health: the data version, counts, stored models and whether each is stale, the sources of the
// observations (latest first), and the registered reasoners.

import { call } from "./api.js";
import { el, show } from "./draw.js";

function table(caption, heads, rows, id) {
  return el("table", { id },
    el("caption", { text: caption }),
    el("thead", {}, el("tr", {}, heads.map((h) => el("th", { scope: "col", text: h })))),
    el("tbody", {}, rows.map((r) => el("tr", {}, r.map((c) => (c instanceof Node ? el("td", {}, c) : el("td", { text: c ?? "" })))))));
}

export async function renderHealth(main, _args, context) {
  context.status = null;                                   // always fresh here
  const s = await context.loadStatus();
  const reasoners = await call("/reasoners");
  const stale = (m) => (m.stale ? el("span", { class: "badge bad", text: "stale" }) : el("span", { class: "badge good", text: "fresh" }));
  show(main, el("h2", { text: "Health" }),
    el("dl", { class: "facts", id: "health-facts" }, [
      ["data version", s.data_version], ["schema", s.schema], ["store", s.store], ["default reasoner", s.reasoner],
      ["object memory over", s.memory_reasoner], ["SPARQL updates", s.allow_updates ? "allowed (with the token)" : "off"],
      ["token", s.token_required ? "required" : "not set (loopback only)"],
    ].map(([k, v]) => [el("dt", { text: k }), el("dd", { text: v })]).flat()),
    table("counts", ["observations", "objects", "triples", "predictions"],
      [[s.counts.observations, s.counts.objects, s.counts.triples, s.counts.predictions].map((n) => n.toLocaleString("en"))], "health-counts"),
    table("stored models", ["reasoner", "version", "trained at", "on observations", "state"],
      s.models.map((m) => [m.name, m.version, m.trained_at, m.observations, stale(m)]), "health-models"),
    s.models.length ? null : el("p", { class: "muted", text: "No model is stored in the KB folder: each reasoner is trained when first asked (linkkb train --kb DIR stores one)." }),
    table("sources of the observations, latest first", ["source", "observations", "latest observation time"],
      s.sources.map((x) => [x.source, x.observations.toLocaleString("en"), x.last_time]), "health-sources"),
    table("registered reasoners", ["name", "version", "package", "stored", "description"],
      reasoners.map((r) => [r.name, r.version, r.package, r.stored ? "yes" : "", r.description]), "health-reasoners"));
}
