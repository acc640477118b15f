// The service's endpoints as the page calls them: the token the person gave (kept in this browser's
// localStorage, or taken from the address's #token=... fragment, which never reaches the server) goes
// with every request; an error comes back as an Error whose message is the server's own text.

const KEY = "linkkb-console-token";

export function token() {
  return localStorage.getItem(KEY) || "";
}

export function setToken(value) {
  if (value) localStorage.setItem(KEY, value);
  else localStorage.removeItem(KEY);
}

// A #token=... fragment (linkkb console prints such an address) is kept, then removed from the bar.
export function takeTokenFromAddress() {
  const m = location.hash.match(/(?:^#|&)token=([^&]+)/);
  if (!m) return;
  setToken(decodeURIComponent(m[1]));
  const rest = location.hash.replace(/(^#|&)token=[^&]+/, "").replace(/^#&/, "#");
  history.replaceState(null, "", location.pathname + location.search + (rest === "#" ? "" : rest));
}

export class ApiError extends Error {
  constructor(status, message, field) {
    super(message);
    this.status = status;
    this.field = field;
  }
}

function explain(status, body) {
  if (status === 401) {
    return token()
      ? "The token was refused: enter the token this server was started with (--token or LINKKB_SERVE_TOKEN)."
      : "This server needs a token: enter the one it was started with (--token or LINKKB_SERVE_TOKEN) above.";
  }
  const text = body && typeof body === "object" && body.error ? body.error : String(body || "").slice(0, 500);
  return `error ${status}: ${text || "the server gave no reason"}`;
}

// fetch with the token; JSON answers parsed, text answers as text; errors thrown as ApiError.
export async function call(path, { method = "GET", json, body, headers = {}, accept, signal, raw = false } = {}) {
  const h = { ...headers };
  const t = token();
  if (t) h["Authorization"] = `Bearer ${t}`;
  if (accept) h["Accept"] = accept;
  if (json !== undefined) {
    h["Content-Type"] = "application/json";
    body = JSON.stringify(json);
  }
  let response;
  try {
    response = await fetch(path, { method, headers: h, body, signal });
  } catch (e) {
    if (e.name === "AbortError") throw e;
    throw new ApiError(0, `the server cannot be reached (${e.message}): is linkkb serve still running?`);
  }
  const type = response.headers.get("content-type") || "";
  if (!response.ok) {
    const payload = type.includes("json") ? await response.json().catch(() => null) : await response.text();
    throw new ApiError(response.status, explain(response.status, payload), payload && payload.field);
  }
  if (raw) return response;
  if (response.status === 204) return null;
  return type.includes("json") ? response.json() : response.text();
}

export function query(params) {
  const q = new URLSearchParams();
  for (const [k, v] of Object.entries(params)) if (v !== undefined && v !== null && v !== "") q.set(k, v);
  const s = q.toString();
  return s ? `?${s}` : "";
}
