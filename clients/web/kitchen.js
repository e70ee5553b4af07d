// The kitchen seen from above (SVG): surfaces where the knowledge base places them, objects on
// the surface the state says, robots at their bases, devices coloured by availability.
// World frame (planner/scenarios/kitchen.json): x along the table, y away from the user.
const SVG = "http://www.w3.org/2000/svg";
const SCALE = 190;                 // px per metre
const ORIGIN = { x: 320, y: 215 }; // px of the world origin
const ROBOT_R = 15;                // px
const KEY_Y = 405;                 // the objects' colour key: rows below the kitchen
const KEY_ROW = 16, KEY_COLS = 7, KEY_W = 90;
const CHIP_ROW = 24, CHIP_COLS = 6, CHIP_W = 104; // devices and people without a place: below the key
const WIDTH = 640;
const ELSEWHERE = [24, 24];        // px: objects on no place the map shows
const ELSEWHERE_W = 150;           // px: how far right their row may run
const POINT_ROOM = [66, 62];       // px: the room objects at a point (a location) may take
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

// Shelves one above another look like one spot from above. Each gets a band of their common
// outline instead, the highest at the back, so that each can be seen, clicked and filled.
// Returns id -> {at: [x, y] (the band's centre), depth}; other surfaces are left out.
export function shelfBands(surfaces, at) {
  const spots = {};
  for (const s of surfaces) {
    if (s.type !== "Shelf" || !s.extent || !s.position || !at[s.id]) continue;
    const key = at[s.id].map((v) => Math.round(v * 100)).join(",");
    (spots[key] ||= []).push(s);
  }
  const bands = {};
  for (const shelves of Object.values(spots)) {
    if (shelves.length < 2) continue;
    shelves.sort((a, b) => (b.position[2] ?? 0) - (a.position[2] ?? 0));
    const depth = shelves[0].extent[1] / shelves.length;
    shelves.forEach((s, i) => {
      const [x, y] = at[s.id];
      bands[s.id] = { at: [x, y + shelves[0].extent[1] / 2 - (i + 0.5) * depth], depth };
    });
  }
  return bands;
}

// Show `text` in `node`, cut with "…" to at most `width` px (ids and labels may be long): a
// name never runs over its neighbours. Cut between characters, not inside a surrogate pair.
function fitText(node, text, width) {
  node.textContent = text;
  if (node.getComputedTextLength() <= width) return;
  const chars = Array.from(text);
  let lo = 0, hi = chars.length - 1; // the longest prefix that fits with its "…"
  while (lo < hi) {
    const mid = Math.ceil((lo + hi) / 2);
    node.textContent = chars.slice(0, mid).join("") + "…";
    if (node.getComputedTextLength() <= width) lo = mid; else hi = mid - 1;
  }
  node.textContent = chars.slice(0, lo).join("") + "…";
}

// A part's label without its whole's ("left cupboard lower" in "left cupboard": "lower").
function shortLabel(s, labelOf) {
  const label = s.label || s.id, whole = labelOf[s.part_of];
  return whole && label.startsWith(`${whole} `) ? label.slice(whole.length + 1) : label;
}

// Where the i-th of `count` objects on one spot goes, relative to the spot, and its scale:
// three to a row 22 px apart and rows 24 px apart, downwards, while that stays inside `room`
// (the width and height in px around the spot); else (a crowded kitchen) a grid packed into
// `room` with the squares shrunk to their spacing, so that they never spill over their
// neighbours, the key or the map's edge, and each can still be clicked.
export function slot(i, count, [w, d]) {
  const rows = Math.ceil(count / 3);
  if (w / 2 >= 29 && d / 2 >= Math.max(11, -4 + (rows - 1) * 24 + 7)) {
    return [((i % 3) - 1) * 22, -4 + Math.floor(i / 3) * 24, 1];
  }
  const [W, H] = [Math.max(0, w - 16), Math.max(0, d - 16)]; // centres: a square's half inside
  const cols = Math.min(count, Math.max(1, Math.round(Math.sqrt(count * W / Math.max(H, 1)))));
  const packed = Math.ceil(count / cols);
  const dx = cols > 1 ? Math.min(22, W / (cols - 1)) : 22;
  const dy = packed > 1 ? Math.min(24, H / (packed - 1)) : 24;
  return [((i % cols) - (cols - 1) / 2) * dx, (Math.floor(i / cols) - (packed - 1) / 2) * dy,
          shrink(Math.min(dx, dy))];
}

// The scale of a 14 px square given `spacing` px to the next: 2 px apart, at most its size.
const shrink = (spacing) => Math.max(0.3, Math.min(1, (spacing - 2) / 14));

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
    this.bands = shelfBands(model.surfaces, this.places);
    this.labelOf = Object.fromEntries(model.surfaces.map((s) => [s.id, s.label || s.id]));
    for (const [id, band] of Object.entries(this.bands)) this.places[id] = band.at;
    this.svg.replaceChildren();
    // Below the kitchen: the objects' key, then the chips; the picture grows with them.
    const keyRows = Math.ceil(model.objectList.length / KEY_COLS);
    this.stripY = KEY_Y + keyRows * KEY_ROW + 29;
    const chips = model.actors.filter((a) => !a.base && !this.places[a.id]).length;
    const height = Math.max(500, this.stripY + Math.ceil(chips / CHIP_COLS) * CHIP_ROW + 6);
    this.svg.setAttribute("viewBox", `0 0 ${WIDTH} ${height}`);
    el("rect", { class: "floor", x: 0, y: 0, width: WIDTH, height }, this.svg);
    const order = { TableSurface: 0, Box: 2, Cupboard: 1, Shelf: 3 };
    this.bases = model.actors.filter((a) => a.base).map((a) => px(a.base));
    this.room = {}; // surface id -> [w, d] px of its outline: where its objects may go
    const surfaces = [...model.surfaces].sort((a, b) => (order[a.type] ?? 4) - (order[b.type] ?? 4));
    for (const s of surfaces) this.drawSurface(s);
    let strip = 0;
    this.chipAt = {};
    for (const a of model.actors) {
      if (a.base) this.drawRobot(a);
      else if (this.places[a.id]) this.drawPlacedDevice(a);
      else this.drawChip(a, strip++);
    }
    this.objects = {};
    model.objectList.forEach((o, i) => this.drawObject(o, i));
    this.drawKey(model.objectList);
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
    el("title", {}, g).textContent = g.dataset.name; // the whole name, where the map cuts it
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
      const band = this.bands[s.id];
      const [w, d] = [s.extent[0] * SCALE, (band ? band.depth : s.extent[1]) * SCALE];
      this.room[s.id] = [w, d];
      el("rect", { x: cx - w / 2, y: cy - d / 2, width: w, height: d, rx: 3 }, g);
      if (band) { // beside its band, on the outer side: inside is for the objects
        const outer = at[0] < 0;
        fitText(el("text", { x: outer ? cx - w / 2 - 3 : cx + w / 2 + 3, y: cy + 3,
                             "text-anchor": outer ? "end" : "start" }, g), shortLabel(s, this.labelOf), 50);
      } else {
        // Shelves are labelled at their bottom edge and cupboards above their outline, clear
        // of the objects inside; the table at its front edge (its back corners are under the
        // cupboards).
        const ty = { Shelf: cy + d / 2 - 3, Cupboard: cy - d / 2 - 3, TableSurface: cy + d / 2 - 4 }[s.type]
          ?? cy - d / 2 + 10;
        fitText(el("text", { x: cx - w / 2 + 3, y: ty }, g), shortLabel(s, this.labelOf), w - 6);
      }
    } else {
      g.setAttribute("class", "surface location");
      el("circle", { cx, cy, r: 3 }, g);
      // A robot standing on it would cover its name: then the name goes beside the robot.
      const under = this.bases.some(([bx, by]) => Math.hypot(bx - cx, by - cy) < ROBOT_R);
      fitText(el("text", under ? { x: cx + ROBOT_R + 3, y: cy + 3 } : { x: cx + 5, y: cy + 12 }, g),
              shortLabel(s, this.labelOf), 60);
    }
    this.clickable(g, "surface", s);
  }

  drawRobot(a) {
    const [cx, cy] = px(a.base);
    const g = el("g", { class: "robot actor" }, this.svg);
    el("circle", { cx, cy, r: ROBOT_R }, g);
    fitText(el("text", { x: cx, y: cy + 3, "text-anchor": "middle" }, g), a.id, 2 * ROBOT_R + 4);
    this.clickable(g, "actor", a);
  }

  drawPlacedDevice(a) {
    const [cx, cy] = px(this.places[a.id]);
    const g = el("g", { class: `device actor ${a.type}` }, this.svg);
    el("rect", { x: cx - 55, y: cy - 48, width: 110, height: 96, rx: 4 }, g);
    fitText(el("text", { x: cx, y: cy - 36, "text-anchor": "middle" }, g), a.label || a.id, 140);
    this.clickable(g, "actor", a);
  }

  drawChip(a, i) {
    const [x, y] = [8 + (i % CHIP_COLS) * CHIP_W, this.stripY + Math.floor(i / CHIP_COLS) * CHIP_ROW];
    const g = el("g", { class: "device actor" }, this.svg);
    this.chipAt[a.id] = [x + CHIP_W - 16, y + 10]; // where what it holds is drawn
    el("rect", { x, y, width: CHIP_W - 4, height: 20, rx: 10 }, g);
    fitText(el("text", { x: x + CHIP_W / 2 - 2, y: y + 13, "text-anchor": "middle" }, g), a.id, CHIP_W - 14);
    this.clickable(g, "actor", a);
  }

  drawObject(o, i) {
    const g = el("g", { class: "object" }, this.svg);
    el("rect", { x: -7, y: -7, width: 14, height: 14, rx: 2, fill: COLOURS[i % COLOURS.length] }, g);
    fitText(el("text", { x: 0, y: 17, "text-anchor": "middle" }, g), o.id, 44); // two spots of the grid
    this.clickable(g, "object", o);
    this.objects[o.id] = g;
  }

  // Every object's colour and name: on the map a crowded spot shows colours only.
  drawKey(objects) {
    const g = el("g", { class: "key", "aria-hidden": "true" }, this.svg);
    objects.forEach((o, i) => {
      const [x, y] = [8 + (i % KEY_COLS) * KEY_W, KEY_Y + Math.floor(i / KEY_COLS) * KEY_ROW];
      el("rect", { x, y: y - 9, width: 10, height: 10, rx: 2, fill: COLOURS[i % COLOURS.length] }, g);
      fitText(el("text", { x: x + 14, y }, g), o.id, KEY_W - 18);
    });
  }

  // Put each object where `where` (state.objects: id -> {relation, surface}) says; objects on
  // the same spot (seen from above) are spread on a small grid, named when there is room (at
  // most two, one name above and one below) and otherwise in the key only. CSS animates the
  // move.
  // An object in something drawn as a chip (the cabinet) sits on the chip, unnamed; one
  // somewhere the map does not show sits in the "elsewhere" corner: never out of sight.
  placeObjects(where) {
    this.where = { ...where };
    const spots = {};
    let elsewhere = false;
    for (const [id, g] of Object.entries(this.objects)) {
      if (!where[id]) { g.style.display = "none"; continue; }
      const surface = where[id].surface, place = this.places[surface];
      const chip = !place && this.chipAt[surface];
      const [x, y] = place ? px(place) : chip || ELSEWHERE;
      elsewhere ||= !place && !chip;
      g.style.display = "";
      (spots[`${Math.round(x / 10)},${Math.round(y / 10)}`] ||= []).push([g, x, y, !place, surface]);
      g.dataset.surface = surface;
    }
    this.svg.querySelector(".elsewhere")?.remove();
    if (elsewhere) {
      el("text", { class: "elsewhere", x: ELSEWHERE[0] - 12, y: ELSEWHERE[1] - 12 },
         this.svg).textContent = "elsewhere";
    }
    for (const here of Object.values(spots)) {
      // Off the map's places, in a row: leftwards from the chip's end, inside the chip, or
      // rightwards from the corner; 16 px apart, closer when many.
      const corner = here[0][3] && !this.chipAt[here[0][4]];
      const run = corner ? ELSEWHERE_W : CHIP_W - 26;
      const step = Math.min(16, run / Math.max(1, here.length - 1));
      // On a spot shared by several surfaces (a shelf and its cupboard) the smallest outline.
      const rooms = here.map(([, , , , surface]) => this.room[surface] || POINT_ROOM);
      const room = [Math.min(...rooms.map((r) => r[0])), Math.min(...rooms.map((r) => r[1]))];
      here.forEach(([g, x, y, off], n) => {
        const [dx, dy, k] = off ? [corner ? n * step : -n * step, 0, shrink(step)]
          : slot(n, here.length, room);
        g.style.transform = `translate(${x + dx}px, ${y + dy}px)` + (k < 1 ? ` scale(${k})` : "");
        const name = g.querySelector("text");
        name.setAttribute("y", n % 2 ? -10 : 17);
        name.style.display = here.length > 2 || off ? "none" : "";
      });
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
