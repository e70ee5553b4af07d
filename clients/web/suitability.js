// The suitability viewer: an agent's Φ map (paper Eq. 1) as horizontal slices from
// GET suitability/{agent}/slice (PNG with its colour scale, occupancy in grey); pick the agent,
// the carried object and the height; click the image for Φ and p1..p6 of every agent there.
// Map sets are built by the service on first use (seconds at 5 cm): the viewer starts a build
// only when asked, and polls while the service answers 202 (Retry-After).
import { api, describe } from "./api.js";
import { h } from "./dom.js";

const RESOLUTION = 0.05; // the coarsest map: the cheapest to build

const fmt = (v) => v.toFixed(2);
const query = (params) => new URLSearchParams(params).toString();

export class SuitabilityViewer {
  constructor(box) {
    this.box = box;
    this.seq = 0; // the latest slice asked for; older answers are dropped
    this.url = null;
    this.asked = new Set(); // objects whose maps are built or being built on request
  }

  async start() {
    try {
      this.index = await api(`suitability?${query({ resolution: RESOLUTION })}`);
    } catch (e) {
      this.box.replaceChildren(h("p", { class: "hint", id: "suitability-missing" },
        `This service does not expose suitability maps (${describe(e)}).`));
      return;
    }
    const { agents, objects, grid } = this.index;
    const res = grid.resolution;
    const zLow = grid.lower[2] + res / 2, zHigh = grid.upper[2] - res / 2;
    const z0 = Math.min(zHigh, Math.max(zLow, zLow + Math.round((0.8 - zLow) / res) * res));
    this.agent = h("select", { id: "suit-agent" }, ...agents.map((a) => h("option", { value: a }, a)));
    this.object = h("select", { id: "suit-object" }, ...objects.map((o) => h("option", { value: o }, o)));
    this.object.value = objects.includes("pasta") ? "pasta" : objects[0];
    this.z = h("input", { id: "suit-z", type: "range", min: zLow.toFixed(3), max: zHigh.toFixed(3),
                          step: String(res), value: z0.toFixed(3) });
    this.zLabel = h("output", { id: "suit-z-value" });
    this.build = h("button", { id: "suit-build", type: "button", onclick: () => {
      this.asked.add(this.object.value);
      this.show();
    } }, "Build Φ maps");
    this.status = h("p", { id: "suit-status", class: "status", role: "status" });
    this.summary = h("p", { id: "suit-summary", "aria-live": "polite" });
    this.image = h("img", { id: "suit-image", alt: "Φ slice", hidden: "" });
    this.image.addEventListener("click", (e) => this.pick(e));
    this.point = h("div", { id: "suit-point", "aria-live": "polite" });
    // The same look-up as a click on the map, for the keyboard: x and y in metres.
    const coord = (i, id) => h("input", { id, type: "number", required: "", step: "any",
      min: grid.lower[i].toFixed(3), max: grid.upper[i].toFixed(3),
      value: ((grid.lower[i] + grid.upper[i]) / 2).toFixed(2), class: "suit-coord" });
    [this.x, this.y] = [coord(0, "suit-x"), coord(1, "suit-y")];
    const at = this.at = h("form", { id: "suit-at", hidden: "", onsubmit: (e) => {
      e.preventDefault();
      this.lookUp(+this.x.value, +this.y.value);
    } },
      h("label", {}, "x ", this.x, " m"), " ", h("label", {}, "y ", this.y, " m"), " ",
      h("button", { type: "submit" }, "Φ at this point"));
    const controls = h("div", { class: "suit-controls" },
      h("label", {}, "agent ", this.agent), h("label", {}, "object ", this.object),
      h("label", {}, "height ", this.z, " ", this.zLabel), this.build);
    this.box.replaceChildren(controls, this.status, this.summary, this.image,
      h("p", { class: "hint" }, "Click the map (or give x and y) for Φ and p1..p6 of every agent at that point."),
      at, this.point,
      h("p", { class: "hint routes" }, "Served by GET /suitability, /suitability/{agent}, " +
        "/suitability/{agent}/slice and /suitability/point (see the API docs)."));
    this.zLabel.value = `${(+this.z.value).toFixed(3)} m`;
    this.agent.addEventListener("change", () => this.refresh());
    this.object.addEventListener("change", () => this.refresh());
    this.z.addEventListener("input", () => { this.zLabel.value = `${(+this.z.value).toFixed(3)} m`; this.refresh(); });
    this.refresh();
  }

  // Show the map now if its set is built (or asked for), else wait for the user to ask.
  refresh() {
    const object = this.object.value;
    if (this.index.maps.some((m) => m.object === object && Math.abs(m.resolution - RESOLUTION) < 1e-9)) {
      this.asked.add(object); // built, stored or building: showing it costs no new build
    }
    if (this.asked.has(object)) return this.show();
    this.seq++; // drop answers still coming for another object
    this.image.hidden = this.at.hidden = true; // a look-up would start a build
    this.summary.textContent = "";
    this.status.textContent = `No Φ maps for ${this.object.value} yet: building takes a few seconds.`;
    this.build.hidden = false;
  }

  params(extra = {}) {
    return query({ object: this.object.value, resolution: RESOLUTION, ...extra });
  }

  async show() {
    const seq = ++this.seq;
    const agent = this.agent.value, object = this.object.value;
    this.build.hidden = true;
    try {
      const response = await fetch(`suitability/${encodeURIComponent(agent)}/slice?${this.params({ z: this.z.value })}`,
                                   { headers: { Accept: "image/png" } });
      if (seq !== this.seq) return;
      if (response.status === 202) { // building: say how far, ask again after Retry-After
        const b = await response.json();
        this.status.textContent = `building the Φ maps for ${b.object}: ${b.stage} (${b.stages_done}/${b.stages})…`;
        const after = Number(response.headers.get("Retry-After") || 2);
        setTimeout(() => { if (seq === this.seq) this.show(); }, after * 1000);
        return;
      }
      if (!response.ok) {
        const problem = await response.json().catch(() => ({}));
        this.status.textContent = `${response.status}: ${problem.detail || response.statusText}`;
        this.status.classList.add("error");
        return;
      }
      const blob = await response.blob();
      if (seq !== this.seq) return;
      if (this.url) URL.revokeObjectURL(this.url);
      this.url = URL.createObjectURL(blob);
      this.image.src = this.url;
      await this.image.decode();
      this.image.hidden = this.at.hidden = false;
      this.image.dataset.z = response.headers.get("X-Slice-Z");
      this.image.alt = `Φ of ${agent} carrying ${object}, slice at z = ${this.image.dataset.z} m`;
      this.image.dataset.agent = agent;
      this.status.classList.remove("error");
      this.status.textContent = "";
      await this.showSummary(agent, seq);
    } catch (e) {
      if (seq === this.seq) { this.status.textContent = describe(e); this.status.classList.add("error"); }
    }
  }

  async showSummary(agent, seq) {
    const s = await api(`suitability/${encodeURIComponent(agent)}?${this.params()}`);
    if (seq !== this.seq || s.status === "building") return;
    const means = ["p1", "p2", "p3", "p4", "p5", "p6"].map((p) => `${p} ${fmt(s.means[p])}`).join(", ");
    this.summary.textContent = s.argmax
      ? `Φ_${agent} max ${fmt(s.max_phi)} at (${s.argmax.map(fmt).join(", ")}) m; ` +
        `${s.reachable_voxels} reachable voxels; means over them: ${means}`
      : `${agent} reaches no voxel carrying ${s.object}.`;
    this.image.dataset.ready = "yes";
  }

  // A click on the map: image pixel -> world (x, y) through the advertised plot box.
  async pick(event) {
    const { plot, grid } = this.index;
    const [left, top, right, bottom] = plot.box;
    const u = event.offsetX * this.image.naturalWidth / this.image.clientWidth;
    const v = event.offsetY * this.image.naturalHeight / this.image.clientHeight;
    if (u < left || u >= right || v < top || v >= bottom) return;
    const x = grid.lower[0] + (u - left) / (right - left) * (grid.upper[0] - grid.lower[0]);
    const y = grid.lower[1] + (bottom - v) / (bottom - top) * (grid.upper[1] - grid.lower[1]);
    [this.x.value, this.y.value] = [x.toFixed(3), y.toFixed(3)];
    await this.lookUp(x, y);
  }

  // Φ and p1..p6 of every agent at (x, y) on the height of the slice shown.
  async lookUp(x, y) {
    try {
      const p = await api(`suitability/point?${this.params({ x, y, z: this.image.dataset.z })}`);
      if (p.status === "building") {
        this.point.replaceChildren(h("p", { class: "hint" }, `the Φ maps for ${p.object} are still being built`));
        return;
      }
      const names = ["phi", "p1", "p2", "p3", "p4", "p5", "p6"];
      this.point.replaceChildren(
        h("p", {}, `at (${p.voxel.map(fmt).join(", ")}) m, carrying ${p.object}:`),
        h("table", { class: "results suit-point" },
          h("thead", {}, h("tr", {}, h("th", {}, "agent"), ...names.map((n) => h("th", {}, n === "phi" ? "Φ" : n)))),
          h("tbody", {}, ...Object.entries(p.agents).map(([a, vals]) =>
            h("tr", { "data-agent": a, class: vals.reached ? "" : "unreached" }, h("td", {}, a),
              ...names.map((n) => h("td", {}, vals.reached ? vals[n].toFixed(3) : "—")))))));
    } catch (e) {
      this.point.replaceChildren(h("p", { class: "error" }, describe(e)));
    }
  }
}
