// DCA studio: the page's behaviour. Plain JavaScript, no libraries; it talks only to the
// server that served it (/api/...). The page's state for tests and tools: window.studio,
// and document.body.dataset.busy ("1" while a request is under way).
"use strict";

const $ = (id) => document.getElementById(id);
const studio = { snapshot: null, diagnostics: [], pending: 0, loads: 0 };
window.studio = studio;

function busy(delta) {
  studio.pending += delta;
  document.body.dataset.busy = studio.pending > 0 ? "1" : "0";
}

async function post(path, body) {
  busy(+1);
  try {
    const r = await fetch(path, {
      method: "POST",
      headers: { "Content-Type": "application/json" },
      body: JSON.stringify(body),
    });
    return await r.json();
  } catch (e) {
    return { error: String(e) };
  } finally {
    busy(-1);
  }
}

function el(tag, cls, text) {
  const e = document.createElement(tag);
  if (cls) e.className = cls;
  if (text !== undefined) e.textContent = text;
  return e;
}

// ------------------------------------------------------------------ editor and diagnostics
function gutter(lines, marks) {
  const g = $("gutter");
  g.textContent = "";
  for (let i = 1; i <= lines; i++) {
    const s = el("span", marks.get(i) || "", String(i));
    s.dataset.line = String(i);
    g.appendChild(s);
    g.appendChild(document.createTextNode("\n"));
  }
}

function offsetOf(text, line, column) {
  const lines = text.split("\n");
  let at = 0;
  for (let i = 0; i < line - 1 && i < lines.length; i++) at += lines[i].length + 1;
  return at + Math.max(0, column - 1);
}

function showDiagnostics(text, diags, error) {
  const box = $("diagnostics");
  box.textContent = "";
  const marks = new Map();
  const lines = text.split("\n");
  for (const d of diags) {
    const sev = d.severity === "error" ? "err" : "warn";
    if (d.line) {
      for (let l = d.line; l <= (d.end_line || d.line); l++) {
        if (marks.get(l) !== "err") marks.set(l, sev);
      }
    }
    const div = el("div", "diag " + d.severity);
    const head = `${d.line ? d.line + ":" + d.column + ": " : ""}${d.severity} ${d.code}: ${d.message}`;
    let body = head;
    if (d.line && d.line <= lines.length) {
      const src = lines[d.line - 1];
      const end = d.end_line === d.line && d.end_column > d.column ? d.end_column : d.column + 1;
      body += `\n  ${src}\n  ${" ".repeat(d.column - 1)}${"^".repeat(Math.max(1, end - d.column))}`;
    }
    if (d.hint) body += `\n  hint: ${d.hint}`;
    div.textContent = body;
    div.dataset.line = d.line || "";
    div.dataset.column = d.column || "";
    div.addEventListener("click", () => {
      if (!d.line) return;
      const src = $("source");
      const a = offsetOf(text, d.line, d.column);
      const b = d.end_line ? offsetOf(text, d.end_line, d.end_column) : a + 1;
      src.focus();
      src.setSelectionRange(a, Math.max(a + 1, b));
    });
    box.appendChild(div);
  }
  if (error) box.appendChild(el("div", "diag error", error));
  if (!diags.length && !error && text.trim()) box.appendChild(el("div", "ok", "no errors, no warnings"));
  gutter(Math.max(1, lines.length), marks);
}

async function load() {
  const text = $("source").value;
  const mine = ++studio.loads;
  const answer = await post("/api/load", { text });
  if (mine !== studio.loads) return; // a later edit has its own answer
  studio.diagnostics = answer.diagnostics || [];
  $("kind").textContent = answer.kind || "";
  showDiagnostics(text, studio.diagnostics, answer.error);
  show(answer.snapshot || null);
}

let timer = null;
function edited() {
  clearTimeout(timer);
  timer = setTimeout(load, 250);
}

// ------------------------------------------------------------------ tree
function treeList(node) {
  const ul = el("ul");
  const li = el("li");
  const cls = "node " + node.status + (node.over ? " over" : "");
  const span = el("span", cls, node.text);
  span.dataset.status = node.over ? "over" : node.status;
  li.appendChild(span);
  li.appendChild(el("span", "status", node.over ? "·" : node.status + (node.where ? "  " + node.where : "")));
  for (const c of node.children) li.appendChild(treeList(c));
  ul.appendChild(li);
  return ul;
}

// ------------------------------------------------------------------ animator and LTS
function show(s) {
  studio.snapshot = s;
  const events = $("events");
  events.textContent = "";
  for (const id of ["blocked", "reaction", "trace", "tree", "lts"]) $(id).textContent = "";
  $("undo").disabled = !s || s.depth === 0;
  if (!s) {
    $("where").textContent = "";
    return;
  }
  $("where").textContent = s.diverged ? `state ${s.state}: the reaction never ends`
    : s.ended ? `state ${s.state}: ended ${s.root_status === "ok" ? "done(main)" : "fail(main)"}`
    : `state ${s.state}, after ${s.depth} event${s.depth === 1 ? "" : "s"}`;
  $("where").dataset.state = String(s.state);
  for (const e of s.events) {
    const b = el("button", "event", `${e.number}  ${e.label}`);
    b.type = "button";
    b.dataset.number = String(e.number);
    b.dataset.label = e.label;
    b.addEventListener("click", () => step(e.number));
    events.appendChild(b);
  }
  if (!s.events.length && !s.ended) events.appendChild(el("span", "none", "no event is possible: a deadlock, or a run that cannot go on"));
  for (const b of s.blocked) $("blocked").appendChild(el("div", "", `${b.instance}: ${b.reason}`));
  for (const st of s.reaction.steps) {
    const li = el("li");
    li.appendChild(el("span", "label", st.label || "·"));
    li.appendChild(el("span", "rule", st.rule + (st.where ? `  [${st.where}]` : "")));
    $("reaction").appendChild(li);
  }
  $("trace").textContent = "run: " + s.trace.join(", ");
  $("tree").appendChild(treeList(s.tree));
  const lts = $("lts");
  lts.dataset.state = String(s.state);
  if (s.svg) {
    lts.innerHTML = s.svg;
    for (const g of lts.querySelectorAll("g.node")) {
      const title = g.querySelector("title");
      if (title && title.textContent === "s" + s.state) g.classList.add("current");
    }
  } else {
    lts.appendChild(el("div", "error", s.svg_error || "no drawing"));
  }
}

async function step(number) {
  const s = studio.snapshot;
  if (!s) return;
  const answer = await post("/api/step", { session: s.session, number });
  if (answer.snapshot) show(answer.snapshot);
  if (answer.error) $("blocked").appendChild(el("div", "", answer.error));
}

async function undo() {
  const s = studio.snapshot;
  if (!s) return;
  const answer = await post("/api/undo", { session: s.session });
  if (answer.snapshot) show(answer.snapshot);
}

// ------------------------------------------------------------------ equivalence
async function compare(ev) {
  ev.preventDefault();
  const options = ["--eq", $("eq-kind").value, "--view", $("eq-view").value];
  if ($("eq-hide").value.trim()) options.push("--hide", $("eq-hide").value.trim());
  const answer = await post("/api/equiv", { a: $("eq-a").value, b: $("eq-b").value, options });
  const out = $("eq-result");
  out.textContent = answer.error || answer.output;
  out.className = answer.equivalent ? "yes" : "no";
  out.dataset.exit = String(answer.exit_code);
}

// ------------------------------------------------------------------ start
async function start() {
  document.body.dataset.busy = "1";
  $("source").addEventListener("input", edited);
  $("undo").addEventListener("click", undo);
  $("equiv").addEventListener("submit", compare);
  const params = new URLSearchParams(location.search);
  let text = params.get("term");
  if (text === null) {
    busy(+1);
    try {
      text = (await (await fetch("/api/initial")).json()).text;
    } finally {
      busy(-1);
    }
  }
  $("source").value = text;
  for (const [key, id] of [["a", "eq-a"], ["b", "eq-b"]]) if (params.get(key) !== null) $(id).value = params.get(key);
  await load();
}

start();
