// The execution of a request: its schedule as a Gantt chart filling in from the execution's
// server-sent events while the objects move on the map, the Stop button, and, after a
// reload, the execution still running.
import { api, describe } from "./api.js";
import { kitchen, model } from "./details.js";
import { $, status } from "./dom.js";
import { Gantt } from "./gantt.js";
import { loadServices } from "./services.js";

const gantt = new Gantt($("#gantt"));
export let following = null; // the EventSource of the execution shown, if any

// Show a request's schedule and follow its execution's events. The stream starts from the
// first event, also when the browser reconnects: events already seen (by id) are skipped.
export function follow(req) {
  following?.close();
  delete $("#request-status").dataset.final;
  const tasks = Object.fromEntries(req.problem.tasks.map((t) => [t.id, t]));
  // The chart starts as planned; a handover (the simulator's suitability stage) splits its
  // task's bar into one segment per agent at the times the item was let go.
  const shown = { ...req.schedule, assignments: [...req.schedule.assignments] };
  const marks = {}, startedAt = {};
  const mark = (task, state) => { marks[task] = state; gantt.mark(task, state); };
  gantt.draw(shown);
  // What the plan leaves out (tasks already done by the state, actors that cannot take part),
  // then why a task did not succeed, as the execution says.
  const notes = [
    ...Object.entries(req.skipped || {}).map(([task, why]) => `skipped task ${task}: ${why}`),
    ...Object.entries(req.excluded || {}).map(([actor, why]) => `left out ${actor}: ${why}`),
  ];
  const showNotes = () => { $("#request-notes").textContent = notes.join("; "); };
  showNotes();
  const total = new Set(req.schedule.assignments.map((a) => a.task)).size;
  let done = 0;
  const running = () => status("#request-status", `execution ${req.execution} running: ${done}/${total} tasks`);
  running();
  const stop = $("#cancel-execution");
  stop.dataset.execution = req.execution;
  stop.hidden = false;
  const source = following = new EventSource(`executions/${req.execution}/events`);
  let seen = -1, lost = false;
  const on = (type, handle) => source.addEventListener(type, (e) => {
    const seq = e.lastEventId === "" ? NaN : Number(e.lastEventId);
    if (seq <= seen) return; // replayed after a reconnect
    if (!Number.isNaN(seq)) seen = seq;
    if (lost) { lost = false; running(); }
    handle(JSON.parse(e.data));
  });
  on("task_started", (ev) => {
    startedAt[ev.task] = ev.sim_time;
    mark(ev.task, "running");
  });
  on("handover", (ev) => {
    const planned = shown.assignments.find((a) => a.task === ev.task);
    const cuts = [startedAt[ev.task] ?? planned?.start ?? 0, ...(ev.times || []), ev.time];
    if (cuts.length !== ev.agents.length + 1) return;
    shown.assignments = shown.assignments.filter((a) => a.task !== ev.task).concat(
      ev.agents.map((robot, i) => ({ task: ev.task, robot, start: cuts[i], finish: cuts[i + 1] })));
    shown.makespan = Math.max(shown.makespan ?? 0, ev.time);
    gantt.draw(shown);
    for (const [task, state] of Object.entries(marks)) gantt.mark(task, state);
  });
  on("task_finished", (ev) => {
    const ok = ev.outcome === "succeeded";
    mark(ev.task, ok ? "done" : "failed");
    if (!ok) {
      notes.push(`task ${ev.task} ${ev.outcome}${ev.error ? `: ${ev.error}` : ""}`);
      showNotes();
    }
    const t = tasks[ev.task];
    if (ok && t && t.object && t.surface) kitchen.moveObject(t.object, t.surface);
    done++;
    running();
  });
  on("execution_finished", async (ev) => {
    source.close();
    if (following === source) following = null;
    if (stop.dataset.execution === req.execution) stop.hidden = true;
    const why = ev.detail ? ` (${ev.detail})` : ""; // the kitchen could not run it, say
    const text = `execution ${req.execution} ${ev.status}: ${done}/${total} tasks${why}`;
    status("#request-status", text, ev.status !== "succeeded");
    try {
      // where the knowledge base now says the objects are, and how each task ended
      const [state, execution] = await Promise.all([api("state"), api(`executions/${req.execution}`)]);
      model.state = state;
      kitchen.placeObjects(state.objects);
      for (const [task, p] of Object.entries(execution.tasks)) {
        if (p.state !== "succeeded" && p.state !== "pending" && p.state !== "cancelled") mark(task, "failed");
      }
    } catch (e) {
      status("#request-status", `${text}; could not show the outcome: ${describe(e)}`, true);
    }
    $("#request-status").dataset.final = ev.status;
    loadServices().catch(() => {}); // what is offered and proposed now
  });
  source.onerror = () => {
    if (following !== source) return;
    if (source.readyState === EventSource.CLOSED) {
      status("#request-status", `execution ${req.execution}: event stream lost (${done}/${total} tasks seen)`, true);
    } else { // the browser retries by itself
      lost = true;
      status("#request-status", `execution ${req.execution}: connection to the service lost, ` +
             `retrying… (${done}/${total} tasks seen)`, true);
    }
  };
}

// Stop the execution shown: its running tasks are aborted, the pending ones cancelled; the
// event stream then ends it on the page as for any other end.
$("#cancel-execution").addEventListener("click", async () => {
  const button = $("#cancel-execution");
  const id = button.dataset.execution;
  button.disabled = true;
  try {
    await api(`executions/${id}/cancel`, { method: "POST" });
    status("#request-status", `execution ${id}: stopping…`);
  } catch (e) {
    status("#request-status", describe(e), true);
  } finally {
    button.disabled = false;
  }
});

// After a reload (or in another tab): follow the execution still running, if any.
export async function resume() {
  const running = (await api("executions")).filter((x) => x.status === "running");
  if (running.length && !following) follow(await api(`requests/${running[running.length - 1].request}`));
}
