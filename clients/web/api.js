// The page's view of the Cassia HTTP API: JSON in and out, errors as ApiError carrying the
// problem+json details (RFC 9457), the bearer token from sessionStorage on writes.
const TOKEN_KEY = "cassia-api-token";

export class ApiError extends Error {
  constructor(status, problem) {
    super(`${status} ${problem.title || ""}: ${problem.detail || ""}`);
    this.status = status;
    this.problem = problem;
  }
}

export const token = () => sessionStorage.getItem(TOKEN_KEY) || "";
export const setToken = (value) =>
  value ? sessionStorage.setItem(TOKEN_KEY, value) : sessionStorage.removeItem(TOKEN_KEY);

// Paths are relative to the page, so the service may sit behind a path prefix.
export async function api(path, { method = "GET", json, body, headers = {} } = {}) {
  const h = { Accept: "application/json", ...headers };
  if (method !== "GET" && token()) h.Authorization = `Bearer ${token()}`;
  if (json !== undefined) {
    h["Content-Type"] = "application/json";
    body = JSON.stringify(json);
  }
  let response;
  try {
    response = await fetch(path, { method, headers: h, body });
  } catch (e) { // no answer at all: the service is down or unreachable
    throw new Error(`The service could not be reached (${e.message}).`);
  }
  if (!response.ok) {
    let problem = {};
    try { problem = await response.json(); } catch { problem = { detail: response.statusText }; }
    throw new ApiError(response.status, problem);
  }
  if (response.status === 204) return null;
  const type = response.headers.get("content-type") || "";
  return type.includes("json") ? response.json() : response.text();
}

// How a user of the page gives the token (the answer to a 401 or 403).
export const TOKEN_HINT = "Paste the service's API token in the API token field at the top " +
  "(the service writes it to DATA_DIR/api-token, or uses CASSIA_API_TOKEN).";

// A problem's fields as one line: "detail (loc: msg; ...)".
export function describe(error) {
  if (!(error instanceof ApiError)) return error instanceof Error ? error.message : String(error);
  const fields = (error.problem.errors || []).map((e) => `${(e.loc || []).join(".")}: ${e.msg}`);
  return `${error.status}: ${error.problem.detail || error.message}` +
         (fields.length ? ` (${fields.join("; ")})` : "") +
         (error.status === 401 || error.status === 403 ? ` ${TOKEN_HINT}` : "");
}
