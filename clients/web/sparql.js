// The page's SPARQL box: a query to POST /sparql, its rows as a table (a graph as Turtle).
import { api, describe } from "./api.js";
import { h } from "./dom.js";

// status(text, error): where the box says how the query went.
export function sparqlBox(form, textarea, results, status) {
  let latest = 0; // the query run last: an earlier one answering after it is dropped
  form.addEventListener("submit", async (e) => {
    e.preventDefault();
    const mine = ++latest;
    status("running…");
    try {
      // The service picks by the query's form: results as JSON, graphs (CONSTRUCT, DESCRIBE) as Turtle.
      const result = await api("sparql", { method: "POST", body: textarea.value, headers: {
        "Content-Type": "application/sparql-query",
        Accept: "application/sparql-results+json, text/turtle;q=0.9" } });
      if (mine !== latest) return;
      const graph = typeof result === "string";
      results.replaceChildren(graph ? h("pre", {}, result) : resultTable(result));
      status(graph ? "graph (Turtle)" : "boolean" in result ? "" : `${result.results.bindings.length} rows`);
    } catch (err) {
      if (mine !== latest) return;
      status(describe(err), true);
      results.replaceChildren();
    }
  });
}

function resultTable(result) {
  if ("boolean" in result) return h("p", { class: "boolean" }, result.boolean ? "yes" : "no");
  const vars = result.head.vars;
  return h("table", { class: "results" },
    h("thead", {}, h("tr", {}, ...vars.map((v) => h("th", {}, v)))),
    h("tbody", {}, ...result.results.bindings.map((b) =>
      h("tr", {}, ...vars.map((v) => h("td", {}, b[v] ? b[v].value : ""))))));
}
