// The kitchen seen from above (SVG): surfaces where the knowledge base places them, objects on
// the surface the state says, robots at their bases, devices coloured by availability.
// World frame (planner/scenarios/kitchen.json): x along the table, y away from the user.
const SVG = "http://www.w3.org/2000/svg";
const SCALE = 190;                 // px per metre
const ORIGIN = { x: 320, y: 215 }; // px of the world origin
const STRIP_Y = 450;               // devices and people without a place: a row at the bottom
const COLOURS = ["#e07a5f", "#3d405b", "#81b29a", "#f2cc8f", "#6d597a", "#118ab2", "#ef476f"];

export const px = ([x, y]) => [ORIGIN.x + x * SCALE, ORIGIN.y - y * SCALE];

function el(name, attrs = {}, parent = null) {
  const node = document.createElementNS(SVG, name);
  for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, v);
  if (parent) parent.appendChild(node);
  return node;
}

// Where each surface (or device with parts, e.g. the fridge's shelf) is: its position, else the
// mean of its parts' positions. Returns id -> [x, y].
export function placesOf(surfaces) {
  const at = {};
  for (const s of surfaces) if (s.position) at[s.id] = s.position.slice(0, 2);
  const parts = {};
  for (const s of surfaces) if (s.part_of && at[s.id]) (parts[s.part_of] ||= []).push(at[s.id]);
  for (const [whole, ps] of Object.entries(parts)) {
    if (!at[whole]) at[whole] = [0, 1].map((i) => ps.reduce((a, p) => a + p[i], 0) / ps.length);
  }
  return at;
}

export class Kitchen {
  constructor(svg, onSelect) {
    this.svg = svg;
    this.onSelect = onSelect;
    this.objects = {};  // id -> <g>
  }

  // model: {surfaces, actors, objects, state}
  render(model) {
    this.model = model;
    this.places = placesOf(model.surfaces);
    this.svg.replaceChildren();
    el("rect", { class: "floor", x: 0, y: 0, width: 640, height: 500 }, this.svg);
    const order = { TableSurface: 0, Box: 2, Cupboard: 1, Shelf: 3 };
    const surfaces = [...model.surfaces].sort((a, b) => (order[a.type] ?? 4) - (order[b.type] ?? 4));
    for (const s of surfaces) this.drawSurface(s);
    let strip = 0;
    for (const a of model.actors) {
      if (a.base) this.drawRobot(a);
      else if (this.places[a.id]) this.drawPlacedDevice(a);
      else this.drawChip(a, strip++);
    }
    this.objects = {};
    model.objectList.forEach((o, i) => this.drawObject(o, i));
    this.placeObjects(model.state.objects);
    this.setAvailability(model.state.actors);
  }

  // Each element is a button for the mouse and the keyboard (Tab to it, Enter or Space).
  clickable(g, kind, record) {
    g.classList.add("clickable");
    g.dataset.kind = kind;
    g.dataset.id = record.id;
    g.dataset.name = `${kind} ${record.label || record.id}`;
    g.setAttribute("tabindex", "0");
    g.setAttribute("role", "button");
    g.setAttribute("aria-label", g.dataset.name);
    const select = () => {
      this.svg.querySelectorAll(".selected").forEach((n) => n.classList.remove("selected"));
      g.classList.add("selected");
      this.onSelect(kind, record);
    };
    g.addEventListener("click", select);
    g.addEventListener("keydown", (e) => {
      if (e.key === "Enter" || e.key === " ") { e.preventDefault(); select(); }
    });
  }

  drawSurface(s) {
    const at = this.places[s.id];
    if (!at) return;
    const g = el("g", { class: `surface ${s.type}` }, this.svg);
    const [cx, cy] = px(at);
    if (s.extent) {
      const [w, d] = [s.extent[0] * SCALE, s.extent[1] * SCALE];
      el("rect", { x: cx - w / 2, y: cy - d / 2, width: w, height: d, rx: 3 }, g);
      // Shelves are labelled at their bottom edge: their cupboard's label is at the top.
      const ty = s.type === "Shelf" ? cy + d / 2 - 3 : cy - d / 2 + 10;
      el("text", { x: cx - w / 2 + 3, y: ty }, g).textContent = s.label || s.id;
    } else {
      g.setAttribute("class", "surface location");
      el("circle", { cx, cy, r: 3 }, g);
      el("text", { x: cx + 5, y: cy + 12 }, g).textContent = s.label || s.id;
    }
    this.clickable(g, "surface", s);
  }

  drawRobot(a) {
    const [cx, cy] = px(a.base);
    const g = el("g", { class: "robot actor" }, this.svg);
    el("circle", { cx, cy, r: 15 }, g);
    el("text", { x: cx, y: cy + 3, "text-anchor": "middle" }, g).textContent = a.id;
    this.clickable(g, "actor", a);
  }

  drawPlacedDevice(a) {
    const [cx, cy] = px(this.places[a.id]);
    const g = el("g", { class: `device actor ${a.type}` }, this.svg);
    el("rect", { x: cx - 55, y: cy - 48, width: 110, height: 96, rx: 4 }, g);
    el("text", { x: cx, y: cy - 36, "text-anchor": "middle" }, g).textContent = a.label || a.id;
    this.clickable(g, "actor", a);
  }

  drawChip(a, i) {
    const [x, y] = [8 + (i % 6) * 104, STRIP_Y + Math.floor(i / 6) * 24];
    const g = el("g", { class: "device actor" }, this.svg);
    el("rect", { x, y, width: 100, height: 20, rx: 10 }, g);
    el("text", { x: x + 50, y: y + 13, "text-anchor": "middle" }, g).textContent = a.id;
    this.clickable(g, "actor", a);
  }

  drawObject(o, i) {
    const g = el("g", { class: "object" }, this.svg);
    el("rect", { x: -7, y: -7, width: 14, height: 14, rx: 2, fill: COLOURS[i % COLOURS.length] }, g);
    el("text", { x: 0, y: 17, "text-anchor": "middle" }, g).textContent = o.id;
    this.clickable(g, "object", o);
    this.objects[o.id] = g;
  }

  // Put each object where `where` (state.objects: id -> {relation, surface}) says; objects on
  // the same spot (seen from above) are spread on a small grid. CSS animates the move.
  placeObjects(where) {
    this.where = { ...where };
    const count = {};
    for (const [id, g] of Object.entries(this.objects)) {
      const place = where[id] && this.places[where[id].surface];
      if (!place) { g.style.display = "none"; continue; }
      g.style.display = "";
      const [x, y] = px(place);
      const key = `${Math.round(x / 10)},${Math.round(y / 10)}`;  // e.g. shelves one above another
      const n = (count[key] = (count[key] || 0) + 1) - 1;
      g.style.transform = `translate(${x + ((n % 3) - 1) * 22}px, ${y - 4 + Math.floor(n / 3) * 24}px)`;
      g.dataset.surface = where[id].surface;
    }
  }

  moveObject(id, surface) {
    this.placeObjects({ ...this.where, [id]: { relation: "on", surface } });
  }

  setAvailability(actors) {
    for (const g of this.svg.querySelectorAll("[data-kind=actor]")) {
      const up = actors[g.dataset.id] !== false;
      g.classList.toggle("available", up);
      g.classList.toggle("unavailable", !up);
      g.setAttribute("aria-label", `${g.dataset.name}, ${up ? "available" : "unavailable"}`);
    }
  }
}
