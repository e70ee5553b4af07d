// The services offered now and the context's proposals: their lists, who would do what
// ("Who and why?"), and a request (or an accepted proposal) handed on to be followed.
import { ApiError, api, describe } from "./api.js";
import { refreshState } from "./details.js";
import { $, h, keepingFocus, status } from "./dom.js";
import { follow, following, resume } from "./execution.js";

let acted = null; // data-focus key of the offer or proposal button used last (see keepingFocus)

// Which offer or proposal button was used last: a re-render gives it its focus back. Cleared
// when the user goes elsewhere, so a later re-render never pulls the focus into the lists.
document.addEventListener("click", (e) => { acted = e.target.closest?.("[data-focus]")?.dataset.focus ?? null; }, true);
document.addEventListener("focusin", (e) => { if (!e.target.closest?.("[data-focus], [data-focus-item]")) acted = null; });

// After a write the service refused (409: the page was out of date), or once it answers again
// after a while unreachable, show what is true now.
export function refreshAll() {
  return Promise.all([refreshState(), loadServices(), following ? null : resume()]).catch(() => {});
}

export async function loadServices() {
  const [offers, recipes] = await Promise.all([api("services/offers"), api("recipes")]);
  const serviceOf = Object.fromEntries(recipes.map((r) => [r.id, r.realizes]));
  await keepingFocus($("#services"), acted, () => $("#services").replaceChildren(...offers.map((o) => {
    const service = serviceOf[o.recipe];
    const why = `offer-${o.recipe}`; // the state line, read out with its Request button
    return h("li", { "data-service": service, "data-focus-item": service || o.recipe, tabindex: "-1" },
      h("strong", {}, service || o.recipe), h("span", {}, `recipe ${o.recipe}`),
      !o.possible ? h("span", { class: "missing", id: why }, `not offered: missing ${o.missing.join(", ")}`)
        : o.ready ? h("span", { id: why }, "offered")
        : o.done ? h("span", { class: "done", id: why }, "offered, nothing to do now: everything is where it would put it")
        : h("span", { class: "busy", id: why, title: Object.values(o.busy).concat(Object.entries(o.in_use)
              .map(([obj, ex]) => `${obj} is still to be moved by execution ${ex}`)).join("\n") },
            `offered, busy now: ${busyText(o)}`),
      h("button", { class: "request", "aria-label": `Request ${service || o.recipe}`, "aria-describedby": why,
                    "data-focus": `request:${service || o.recipe}`, onclick: () => request(service),
                    ...(o.ready && service ? {} : { disabled: "" }) }, "Request"),
      h("button", { class: "why", "aria-label": `Who and why: ${service || o.recipe}`,
                    "data-focus": `why:${service || o.recipe}`, onclick: () => showComposition(service) }, "Who and why?"));
  })));
  await loadProposals();
}

// What running executions hold of an offer: a request now would be refused as busy.
function busyText(o) {
  const actors = Object.keys(o.busy), objects = Object.keys(o.in_use);
  return [actors.length ? actors.join(", ") : "", objects.length ? `moving ${objects.join(", ")}` : ""]
    .filter(Boolean).join("; ");
}

// Proactive offers: the context proposes a service; the user accepts (it is requested) or declines.
async function loadProposals() {
  const proposals = await api("services/proposals");
  await keepingFocus($("#proposals"), acted, () => $("#proposals").replaceChildren(...proposals.map((p) =>
    h("li", { "data-proposal": p.id, class: p.status, "data-focus-item": p.id, tabindex: "-1" },
      h("strong", {}, p.service), h("span", {}, `because ${p.reason}`), h("span", { class: "proposal-status" }, p.status),
      ...(p.status === "proposed" ? [
        h("button", { class: "accept", "aria-label": `Accept: ${p.service}, because ${p.reason}`,
                      "data-focus": `accept:${p.id}`, onclick: () => start(`accepting ${p.id}…`,
          () => api(`services/proposals/${p.id}/accept`, { method: "POST" })) }, "Accept"),
        h("button", { class: "decline", "aria-label": `Decline: ${p.service}, because ${p.reason}`,
                      "data-focus": `decline:${p.id}`, onclick: () => decline(p.id) }, "Decline")] : [])))));
}

async function decline(id) {
  // Both answers off until this one is in: a double click sent it twice (the second refused).
  const buttons = [...document.querySelectorAll(`[data-proposal="${CSS.escape(id)}"] button`)];
  buttons.forEach((b) => { b.disabled = true; });
  try {
    await api(`services/proposals/${id}/decline`, { method: "POST" });
    await loadProposals();
  } catch (e) {
    status("#request-status", describe(e), true);
    buttons.forEach((b) => { b.disabled = false; });
    if (e instanceof ApiError) await refreshAll();
  }
}

// The skills composing a service: per task, the capable actors by competence now, and why.
async function showComposition(service) {
  let c;
  try {
    c = await api(`services/${service}/composition`);
  } catch (e) {
    $("#details").replaceChildren(h("h3", {}, `who does what in ${service}`), h("p", { class: "error" }, describe(e)));
    return;
  }
  $("#details").replaceChildren(h("h3", {}, `who does what in ${service}`),
    h("table", { class: "results composition" },
      h("thead", {}, h("tr", {}, ...["task", "capability", "chosen", "competence", "why"].map((t) => h("th", {}, t)))),
      h("tbody", {}, ...c.tasks.map((t) => {
        const best = t.candidates[0];
        return h("tr", {}, h("td", {}, t.task), h("td", {}, t.capability), h("td", {}, t.chosen || "nobody"),
          h("td", {}, best ? best.factor.toFixed(2) : ""), h("td", {}, best ? best.why : ""));
      }))));
}

async function request(service) {
  start(`requesting ${service}…`, () => api(`services/${service}/requests`, { method: "POST", json: {} }));
}

// Send a request (or accept a proposal) with `send`, then follow its execution.
async function start(text, send) {
  status("#request-status", text);
  delete $("#request-status").dataset.final;
  // No second request from a double click while this one is on its way.
  const buttons = [...document.querySelectorAll("button.request:enabled, button.accept:enabled")];
  buttons.forEach((b) => { b.disabled = true; });
  let req;
  try {
    req = await send();
  } catch (e) {
    buttons.forEach((b) => { b.disabled = false; });
    status("#request-status", describe(e), true);
    if (e instanceof ApiError) await refreshAll(); // e.g. another tab has done it meanwhile
    return;
  }
  buttons.forEach((b) => { b.disabled = false; });
  loadServices().catch(() => {}); // its robots and objects are busy now
  follow(req);
}
