// SPARQL: an editor (the predeclared prefixes listed, insertable), the results as a table, each of
// the protocol's formats to download, and updates only when the server accepts them.

import { call } from "./api.js";
import { el, errorBox, show } from "./draw.js";

const EXAMPLE = `SELECT ?object ?class ?room ?location WHERE {
  ?obs lk:ofObject ?object ; lk:class ?class ; lk:room ?room ; lk:location ?location .
} LIMIT 20`;
const SELECT_TYPES = [["json", "application/sparql-results+json"], ["xml", "application/sparql-results+xml"],
                      ["csv", "text/csv"], ["tsv", "text/tab-separated-values"]];
const GRAPH_TYPES = [["ttl", "text/turtle"], ["nt", "application/n-triples"], ["nq", "application/n-quads"],
                     ["trig", "application/trig"], ["rdf", "application/rdf+xml"]];
const ANY = "application/sparql-results+json, text/turtle;q=0.9";
let lastText = EXAMPLE;

export async function renderSparql(main, _args, context) {
  let status = { prefixes: {}, allow_updates: false };
  let statusError = null;
  try {
    status = await context.loadStatus();
  } catch (e) {
    statusError = e;
  }
  const editor = el("textarea", { id: "sparql-text", rows: 10, cols: 90, spellcheck: "false" });
  editor.value = lastText;
  const out = el("div", { id: "sparql-out", "aria-live": "polite" });
  const format = el("select", { id: "sparql-format" },
    el("optgroup", { label: "SELECT / ASK" }, SELECT_TYPES.map(([n, t]) => el("option", { value: t, text: `${n} (${t})` }))),
    el("optgroup", { label: "CONSTRUCT / DESCRIBE" }, GRAPH_TYPES.map(([n, t]) => el("option", { value: t, text: `${n} (${t})` }))));
  const prefixes = Object.entries(status.prefixes).map(([p, iri]) =>
    el("button", { type: "button", class: "chip", title: iri, onclick: () => insert(editor, `PREFIX ${p}: <${iri}>\n`, true) }, `${p}:`));
  const run = () => runQuery(editor.value, out);
  editor.addEventListener("keydown", (ev) => { if (ev.key === "Enter" && (ev.ctrlKey || ev.metaKey)) { ev.preventDefault(); run(); } });
  editor.addEventListener("input", () => { lastText = editor.value; });
  show(main, el("h2", { text: "SPARQL" }),
    statusError ? errorBox(statusError) : null,
    el("p", { class: "muted" }, "Predeclared prefixes (no PREFIX line needed; click to insert one): ", prefixes),
    el("label", { for: "sparql-text", class: "block", text: "Query" }), editor,
    el("div", { class: "row" },
      el("button", { type: "button", id: "sparql-run", onclick: run }, "Run (Ctrl+Enter)"),
      el("label", { for: "sparql-format", text: "Download as" }), format,
      el("button", { type: "button", id: "sparql-download", onclick: () => download(editor.value, format.value, out) }, "Download"),
      el("button", { type: "button", id: "sparql-update", disabled: !status.allow_updates,
                     title: status.allow_updates ? "send the text as a SPARQL update" : "this server accepts no updates (linkkb serve --allow-updates --token ...)",
                     onclick: () => runUpdate(editor.value, out) }, "Run as update"),
      status.allow_updates ? null : el("span", { class: "muted", text: "updates are off on this server" })),
    out);
}

function insert(editor, text, atStart) {
  editor.value = atStart ? text + editor.value : editor.value + text;
  lastText = editor.value;
  editor.focus();
}

async function runQuery(text, out) {
  show(out, el("p", { class: "muted", text: "Running..." }));
  const t0 = performance.now();
  try {
    const r = await call("/sparql", { method: "POST", body: text, headers: { "Content-Type": "application/sparql-query" }, accept: ANY, raw: true });
    const type = r.headers.get("content-type") || "";
    const ms = (performance.now() - t0).toFixed(0);
    if (type.includes("json")) drawResults(out, await r.json(), ms);
    else show(out, el("p", { class: "muted", text: `a graph, in ${ms} ms` }), el("pre", { class: "graph", text: await r.text() }));
  } catch (e) {
    show(out, errorBox(e));
  }
}

function term(b) {
  if (!b) return "";
  if (b.type === "literal") return b.value + (b["xml:lang"] ? `@${b["xml:lang"]}` : "");
  return b.value;
}

function drawResults(out, res, ms) {
  if ("boolean" in res) {
    show(out, el("p", { class: "answered", id: "sparql-boolean", text: `ASK: ${res.boolean} (${ms} ms)` }));
    return;
  }
  const vars = res.head.vars, rows = res.results.bindings;
  show(out, el("table", { class: "results", id: "sparql-table" },
    el("caption", { text: `${rows.length} row${rows.length === 1 ? "" : "s"} in ${ms} ms` }),
    el("thead", {}, el("tr", {}, vars.map((v) => el("th", { scope: "col", text: `?${v}` })))),
    el("tbody", {}, rows.slice(0, 1000).map((b) => el("tr", {}, vars.map((v) => el("td", { text: term(b[v]) })))))),
  rows.length > 1000 ? el("p", { class: "muted", text: "the first 1,000 rows are shown; download for all" }) : null);
}

async function download(text, type, out) {
  try {
    const r = await call("/sparql", { method: "POST", body: text, headers: { "Content-Type": "application/sparql-query" }, accept: type, raw: true });
    const blob = await r.blob();
    const ext = [...SELECT_TYPES, ...GRAPH_TYPES].find(([, t]) => t === type)[0];
    const a = el("a", { href: URL.createObjectURL(blob), download: `linkkb-results.${ext}` });
    document.body.append(a);
    a.click();
    a.remove();
  } catch (e) {
    show(out, errorBox(e));
  }
}

async function runUpdate(text, out) {
  try {
    await call("/sparql", { method: "POST", body: text, headers: { "Content-Type": "application/sparql-update" } });
    show(out, el("p", { class: "answered", text: "The update was applied." }));
  } catch (e) {
    show(out, errorBox(e));
  }
}
