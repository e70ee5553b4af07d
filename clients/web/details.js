// The kitchen panel and the details panel: the knowledge base as the map draws it, what a
// click on the map shows, and the writes made from there (an object moved by hand, an actor
// taken offline or brought back).
import { api, describe } from "./api.js";
import { $, h } from "./dom.js";
import { Kitchen } from "./kitchen.js";
import { loadServices } from "./services.js";
import { loadUnits, withUnit } from "./units.js";

export const kitchen = new Kitchen($("#kitchen"), openDetails);
// The surfaces, actors and objects (objectList) the page drew, and the state as last read.
export let model = null;
let opened = 0; // the latest details asked for; an older answer is dropped

export async function load() {
  const [surfaces, actors, objects, state] = await Promise.all(
    [...["surfaces", "actors", "objects", "state"].map((p) => api(p)), loadUnits()]);
  model = { surfaces, actors, objectList: objects, state };
  kitchen.render(model);
}

// Where the objects are and who is available, as the knowledge base says now: another tab or
// client may have changed it since this page drew it.
export async function refreshState() {
  model.state = await api("state");
  kitchen.placeObjects(model.state.objects);
  kitchen.setAvailability(model.state.actors);
}

// A click on the map: the details at once, then again if the knowledge base has changed since
// the page was drawn (a stale page showed an object where it no longer was).
async function openDetails(kind, record) {
  const mine = ++opened;
  const seen = () => JSON.stringify([model.state.objects, model.state.actors]);
  const before = seen();
  const shown = showDetails(kind, record);
  let stale = null;
  try { await refreshState(); } catch (e) { stale = e; }
  await shown;
  if (mine !== opened) return;
  if (seen() !== before) {
    const focused = document.activeElement?.id;
    await showDetails(kind, record);
    if (focused) document.getElementById(focused)?.focus();
  }
  if (stale) $("#details").append(h("p", { class: "error" }, `may be out of date: ${describe(stale)}`));
}

async function showDetails(kind, record) {
  const box = $("#details");
  const facts = h("dl");
  for (const [k, v] of Object.entries(record)) {
    if (v === null || v === undefined || k === "capabilities" || (Array.isArray(v) && !v.length)) continue;
    facts.append(h("dt", {}, k), h("dd", {}, withUnit(k, v)));
  }
  const parts = [h("h3", {}, `${kind} ${record.id}`), facts];
  if (kind === "object") {
    const where = kitchen.where[record.id];
    if (where) facts.append(h("dt", {}, "where"), h("dd", {}, `${where.relation} ${where.surface}`));
    parts.push(moveForm(record.id, where));
  }
  if (kind === "surface") {
    const here = Object.entries(kitchen.where).filter(([, w]) => w.surface === record.id).map(([o]) => o);
    facts.append(h("dt", {}, "holds"), h("dd", {}, here.join(", ") || "nothing"));
    const reaching = model.actors.filter((a) => (a.reaches || []).includes(record.id)).map((a) => a.id);
    if (reaching.length) facts.append(h("dt", {}, "reached by"), h("dd", {}, reaching.join(", ")));
  }
  if (kind === "actor") {
    const up = model.state.actors[record.id] !== false;
    facts.append(h("dt", {}, "available"), h("dd", {}, up ? "yes" : "no"));
    let caps = [];
    try {
      caps = await Promise.all((record.capabilities || []).map((c) => api(`capabilities/${c}`)));
    } catch (e) {
      parts.push(h("p", { class: "error" }, `capabilities: ${describe(e)}`));
    }
    if (caps.length) {
      parts.push(h("h3", {}, "capabilities"), h("ul", { class: "caps" }, ...caps.map((c) =>
        h("li", {}, c.id, " ", h("small", {}, "⊑ " + c.ancestors.filter((a) => a !== c.id).join(", "))))));
    }
    // The wanted value is read at click time: the state may have changed since this was drawn.
    parts.push(h("button", { id: "toggle-availability", onclick: (e) => {
      e.target.disabled = true;
      setAvailable(record.id, model.state.actors[record.id] === false);
    } }, up ? "Take offline" : "Bring online"));
  }
  box.replaceChildren(...parts);
}

// Tell the knowledge base an object is somewhere else (it was moved by hand, new groceries
// came): a location event. The places are the surfaces and what holds them (the fridge).
function moveForm(id, where) {
  const holders = model.surfaces.map((s) => s.part_of).filter((w) => w && !model.surfaces.some((s) => s.id === w));
  const places = [...new Set([...model.surfaces.filter((s) => s.type !== "Location").map((s) => s.id), ...holders])].sort();
  const select = h("select", { id: "move-to", "aria-label": `where ${id} is now` },
    ...places.map((p) => h("option", { value: p, ...(where?.surface === p ? { selected: "" } : {}) }, p)));
  return h("form", { id: "move-object", onsubmit: (e) => { e.preventDefault(); moveObject(id, select.value); } },
    h("label", {}, "now on or in ", select), " ", h("button", { type: "submit" }, "Record the move"));
}

async function moveObject(id, surface) {
  const holder = model.surfaces.find((s) => s.id === surface);
  const relation = ["Box", "Cupboard"].includes(holder?.type) ? "inside" : "on";
  const controls = [$("#move-object button"), $("#move-to")];
  controls.forEach((c) => { c.disabled = true; }); // until the details show the move
  try {
    await api("state/events", { method: "POST", json: { entity: id, kind: "location", value: surface, relation } });
    model.state = await api("state");
    kitchen.placeObjects(model.state.objects);
    await loadServices(); // e.g. groceries back in the box: unpacking has work again
    await showDetails("object", model.objectList.find((o) => o.id === id));
    $("#move-to")?.focus();
  } catch (e) {
    showWriteError(e);
    controls.forEach((c) => { c.disabled = false; });
    controls[0].focus(); // disabling it dropped the focus
  }
}

// A refused write in the details: one line saying why (replacing the previous one).
function showWriteError(e) {
  $("#details .write-error")?.remove();
  $("#details").append(h("p", { class: "error write-error", role: "alert" }, describe(e)));
}

async function setAvailable(id, available) {
  try {
    await api("state/events", { method: "POST", json: { entity: id, kind: "availability", value: available } });
    model.state = await api("state");
    kitchen.setAvailability(model.state.actors);
    await loadServices();
    await showDetails("actor", model.actors.find((a) => a.id === id));
    $("#toggle-availability")?.focus(); // keep a keyboard user's place
  } catch (e) {
    showWriteError(e);
    const button = $("#toggle-availability");
    if (button) { button.disabled = false; button.focus(); } // e.g. give the token, then try again
  }
}
