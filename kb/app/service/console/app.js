// The console's shell: the token form, the views by the address's #fragment, the status line.

import { call, setToken, takeTokenFromAddress, token } from "./api.js";
import { errorBox, show } from "./draw.js";
import { renderAsk } from "./view_ask.js";
import { renderHealth } from "./view_health.js";
import { renderHome } from "./view_home.js";
import { renderObject, renderObjects } from "./view_objects.js";
import { renderSparql } from "./view_sparql.js";

const VIEWS = { objects: renderObjects, object: renderObject, ask: renderAsk, home: renderHome,
                sparql: renderSparql, health: renderHealth };
const context = { status: null };

// The server's status (prefixes, whether updates are allowed), fetched once a token works.
context.loadStatus = async function () {
  if (!context.status) context.status = await call("/console/status");
  return context.status;
};

context.loadReasoners = async function () {
  if (!context.reasoners) context.reasoners = await call("/reasoners");
  return context.reasoners;
};

function notice(text, kind = "") {
  const n = document.getElementById("notice");
  n.textContent = text;
  n.className = `notice ${kind}`;
}

async function checkAccess() {
  try {
    const s = await context.loadStatus();
    document.getElementById("served").textContent =
      `${s.schema} schema · ${s.store} store · data version ${s.data_version.slice(0, 8)}`;
    notice(token() ? "Token accepted." : "");
  } catch (e) {
    notice(e.message, "error");
  }
}

async function route() {
  const [name, ...rest] = (location.hash.replace(/^#/, "") || "objects").split("/");
  const view = VIEWS[name] ? name : "objects";
  for (const a of document.querySelectorAll("nav a[data-view]")) {
    const on = a.dataset.view === (view === "object" ? "objects" : view);
    if (on) a.setAttribute("aria-current", "page");
    else a.removeAttribute("aria-current");
  }
  const main = document.getElementById("view");
  try {
    await VIEWS[view](main, rest.map(decodeURIComponent), context);
  } catch (e) {
    show(main, errorBox(e));
  }
}

function start() {
  takeTokenFromAddress();
  const input = document.getElementById("token");
  input.value = token();
  document.getElementById("token-form").addEventListener("submit", (ev) => {
    ev.preventDefault();
    setToken(input.value.trim());
    context.status = null;
    checkAccess().then(route);
  });
  window.addEventListener("hashchange", route);
  checkAccess();
  route();
}

start();
