// The schedule as a Gantt chart (agents × time), filled in live from the execution's events:
// planned bars are outlined, running ones yellow, finished ones solid. A task split between
// agents (a handover: more than one segment) is hatched, with a dashed arrow from one
// segment to the next — the same rule as clients/gantt.py.
const SVG = "http://www.w3.org/2000/svg";
const LEFT = 70, RIGHT = 20, ROW = 26, TOP = 18, WIDTH = 700;

function el(name, attrs = {}, parent = null) {
  const node = document.createElementNS(SVG, name);
  for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, v);
  if (parent) parent.appendChild(node);
  return node;
}

export class Gantt {
  constructor(svg) { this.svg = svg; }

  draw(schedule) {
    const segments = schedule.assignments || [];
    const robots = [...new Set(segments.map((s) => s.robot))].sort();
    const makespan = schedule.makespan ?? Math.max(0, ...segments.map((s) => s.finish));
    const height = TOP + ROW * robots.length + 22;
    const x = (t) => LEFT + (t / (makespan || 1)) * (WIDTH - LEFT - RIGHT);
    const y = (robot) => TOP + ROW * robots.indexOf(robot);
    this.svg.setAttribute("viewBox", `0 0 ${WIDTH} ${height}`);
    this.svg.replaceChildren();
    const defs = el("defs", {}, this.svg);
    const hatch = el("pattern", { id: "hatch", width: 6, height: 6, patternUnits: "userSpaceOnUse",
                                  patternTransform: "rotate(45)" }, defs);
    el("rect", { width: 6, height: 6, fill: "#cfe0f3" }, hatch);
    el("line", { x1: 0, y1: 0, x2: 0, y2: 6, stroke: "#3b5f88", "stroke-width": 2 }, hatch);
    const arrow = el("marker", { id: "arrow", viewBox: "0 0 10 10", refX: 9, refY: 5,
                                 markerWidth: 6, markerHeight: 6, orient: "auto" }, defs);
    el("path", { d: "M0,0 L10,5 L0,10 z", fill: "#222" }, arrow);

    const axis = el("g", { class: "axis" }, this.svg);
    const step = makespan > 240 ? 60 : 30;
    for (let t = 0; t <= makespan; t += step) {
      el("line", { x1: x(t), x2: x(t), y1: TOP - 4, y2: height - 18 }, axis);
      el("text", { x: x(t), y: height - 6, "text-anchor": "middle" }, axis).textContent = `${t} s`;
    }
    robots.forEach((r) => {
      el("text", { class: "row-label", x: 4, y: y(r) + ROW / 2 + 4 }, this.svg).textContent = r;
    });

    const byTask = {};
    for (const s of segments) (byTask[s.task] ||= []).push(s);
    // The chart's text alternative (it is one image to a screen reader): what it shows.
    this.svg.setAttribute("aria-label", `Gantt chart: ${Object.keys(byTask).length} tasks on ` +
      `${robots.join(", ") || "no agent"}, makespan ${makespan.toFixed(1)} s`);
    this.bars = {};
    for (const [task, segs] of Object.entries(byTask)) {
      segs.sort((a, b) => a.start - b.start);
      const split = segs.length > 1;
      this.bars[task] = segs.map((s, i) => {
        const g = el("g", { class: `bar planned${split ? " handover" : ""}`,
                            "data-task": task, "data-robot": s.robot }, this.svg);
        el("rect", { x: x(s.start), y: y(s.robot) + 3, width: Math.max(2, x(s.finish) - x(s.start)),
                     height: ROW - 6, rx: 2 }, g);
        el("text", { x: (x(s.start) + x(s.finish)) / 2, y: y(s.robot) + ROW / 2 + 3,
                     "text-anchor": "middle" }, g).textContent =
          split ? `${task} (${i + 1}/${segs.length})` : task;
        el("title", {}, g).textContent = `task ${task} · ${s.robot} · ${s.start.toFixed(1)}–${s.finish.toFixed(1)} s`;
        if (split && i + 1 < segs.length) {
          const next = segs[i + 1];
          el("path", { class: "handover-link", d: `M${x(s.finish)},${y(s.robot) + ROW / 2} ` +
                       `L${x(next.start)},${y(next.robot) + ROW / 2}` }, this.svg);
        }
        return g;
      });
    }
    el("line", { class: "makespan", x1: x(makespan), x2: x(makespan), y1: TOP - 6,
                 y2: height - 18 }, this.svg);
    el("text", { class: "makespan-label", x: x(makespan) - 2, y: TOP - 8, "text-anchor": "end" },
       this.svg).textContent = `makespan ${makespan.toFixed(1)} s`;
  }

  // state: "running", "done" or "failed"
  mark(task, state) {
    for (const g of this.bars?.[task] || []) {
      g.classList.remove("planned", "running", "done", "failed");
      g.classList.add(state);
    }
  }
}
