// Cassia's web page: the kitchen, the services offered now, a request's schedule filling in
// live from its execution's server-sent events, suitability maps, and a SPARQL box.
// The parts: details.js (the map and the details panel), services.js (offers, proposals,
// requests), execution.js (following an execution); they call each other's functions only
// once the page has started, so their imports of one another are safe.
import { api, describe, setToken, token } from "./api.js";
import { load } from "./details.js";
import { $, status } from "./dom.js";
import { resume } from "./execution.js";
import { loadServices, refreshAll } from "./services.js";
import { sparqlBox } from "./sparql.js";
import { SuitabilityViewer } from "./suitability.js";

// ---- token ----
// Kept for this tab once the service has said it is its token (GET token: 204, else 401/403);
// a wrong one is not kept, so it is told now and not at the first refused request.
async function showToken() {
  if (!token()) {
    status("#token-status", "no token: requests will be refused (paste the one in DATA_DIR/api-token)");
    return;
  }
  try {
    await api("token", { headers: { Authorization: `Bearer ${token()}` } });
    status("#token-status", "token kept for this tab");
  } catch (e) {
    if (e.status === 401 || e.status === 403) {
      setToken("");
      status("#token-status", `not kept: the service refuses this token (${describe(e)})`, true);
    } else {
      status("#token-status", `token kept for this tab, not checked: ${describe(e)}`, true);
    }
  }
}
$("#token-form").addEventListener("submit", (e) => {
  e.preventDefault();
  const value = $("#token").value.trim();
  // An HTTP header carries no other characters (fetch would throw); the service's tokens are ASCII.
  if (/[^\x20-\x7e]/.test(value)) {
    status("#token-status", "not kept: a token is printable ASCII (as in DATA_DIR/api-token).", true);
    return;
  }
  setToken(value);
  $("#token").value = "";
  showToken();
});

// ---- suitability maps (clients/web/suitability.js) ----
const loadSuitability = () => new SuitabilityViewer($("#suitability")).start();

// ---- SPARQL (clients/web/sparql.js) ----
sparqlBox($("#sparql-form"), $("#sparql-query"), $("#sparql-results"),
          (text, error) => status("#sparql-status", text, error));

// ---- start: read everything (again once the service answers, if it did not at first) ----
function start() {
  return Promise.all([load(), loadServices(), loadSuitability()])
    .then(() => resume().catch((e) =>
      status("#request-status", `could not look for a running execution: ${describe(e)}`, true)))
    .then(() => document.body.dataset.ready = "yes")
    .catch((e) => { document.body.dataset.ready = "error"; status("#request-status", describe(e), true); });
}

// ---- the connection ----
// Asked every few seconds: a page left open says when the service is not answering, and once
// it answers again (restarted, say, or written to by others meanwhile) shows what is true now.
const HEALTH_EVERY_MS = 5000;
let answering = true;
setInterval(async () => {
  const ok = await fetch("health", { cache: "no-store" }).then((r) => r.ok, () => false);
  if (ok === answering) return;
  answering = ok;
  $("#connection").hidden = ok;
  $("#connection").textContent = ok ? "" : "The service is not answering: asking again every 5 s…";
  if (!ok) return;
  if (document.body.dataset.ready !== "error") return refreshAll();
  status("#request-status", "");
  start();
}, HEALTH_EVERY_MS);

showToken();
start();
