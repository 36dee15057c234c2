// The studio's pages: templates (sliders, live pattern, drape), datasets (grid, garment page). Plain JS, no
// build step; every drawing and check is done by the server, the page only shows what it answers.
"use strict";

const $ = (sel, root = document) => root.querySelector(sel);
const el = (tag, attrs = {}, ...kids) => {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "text") e.textContent = v;
    else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
    else e.setAttribute(k, v);
  }
  for (const k of kids) e.append(k);
  return e;
};

function showError(msg) {
  const e = $("#error");
  e.textContent = msg || "";
  e.hidden = !msg;
}

async function api(path, body, raw) {
  const init = body === undefined ? {} : { method: "POST", body: raw ? body : JSON.stringify(body), headers: { "content-type": "application/json" } };
  const r = await fetch(path, init);
  const text = await r.text();
  let j = null;
  try { j = JSON.parse(text); } catch (_) { /* not JSON */ }
  if (!r.ok) throw new Error((j && j.error) || `${r.status} ${text}`);
  return j;
}

// ---------------------------------------------------------------- templates

const tpl = { id: null, info: null, values: {}, seed: 1, index: 0, inflight: false, dirty: false, draws: 0, viewer: null, job: null };

async function templatesPage(id) {
  const view = $("#view");
  view.innerHTML = "";
  const list = el("ul", { id: "template-list" });
  const upload = el("input", { type: "file", id: "upload", accept: ".json,application/json" });
  upload.addEventListener("change", async () => {
    const f = upload.files[0];
    if (!f) return;
    try {
      const r = await api(`/api/templates/upload?name=${encodeURIComponent(f.name)}`, await f.text(), true);
      location.hash = `#/templates/${encodeURIComponent(r.id)}`;
    } catch (e) { showError(e.message); }
  });
  const left = el("div", {}, el("div", { class: "box" }, el("h3", { text: "Templates" }), list),
    el("div", { class: "box" }, el("label", { text: "Upload a template JSON " }), upload));
  const params = el("div", { class: "box", id: "params" });
  const right = el("div", {},
    el("div", { class: "box" },
      el("button", { id: "btn-default", text: "Default", onclick: () => setValues({}) }), " ",
      el("label", { text: "seed " }), el("input", { id: "seed", type: "number", value: String(tpl.seed), style: "width:6em" }), " ",
      el("button", { id: "btn-random", text: "Random", onclick: randomDesign }), " ",
      el("button", { id: "btn-download", text: "Download spec", onclick: downloadSpec }), " ",
      el("span", { id: "design-name" })),
    el("div", { id: "intersection", class: "warn", hidden: "" }),
    el("div", { class: "box", id: "pattern" }),
    el("div", { class: "box" }, el("h3", { text: "Constraints" }), el("div", { id: "constraints" })),
    drapeBox());
  view.append(el("div", { class: "cols" }, left, params, right));
  const all = await api("/api/templates");
  for (const t of all.templates) {
    const li = el("li", { "data-id": t.id, onclick: () => { location.hash = `#/templates/${encodeURIComponent(t.id)}`; } },
      t.name + " ", el("small", { text: t.source }));
    list.append(li);
  }
  fillDrapeChoices(all.bodies);
  const chosen = id || (all.templates[0] && all.templates[0].id);
  if (chosen) await selectTemplate(chosen);
}

async function selectTemplate(id) {
  for (const li of document.querySelectorAll("#template-list li")) li.classList.toggle("selected", li.dataset.id === id);
  try {
    const info = await api(`/api/template?id=${encodeURIComponent(id)}`);
    showError("");
    tpl.id = id; tpl.info = info; tpl.index = 0;
    buildSliders(info);
    setValues({});
  } catch (e) {
    showError(e.message);
    $("#params").innerHTML = "";
    $("#pattern").innerHTML = "";
  }
}

function buildSliders(info) {
  const box = $("#params");
  box.innerHTML = "";
  box.append(el("h3", { text: `${info.name} parameters` }));
  for (const p of info.parameters) {
    p.range.forEach(([lo, hi], k) => {
      const label = p.list ? `${p.name}[${k}]` : p.name;
      const step = (hi - lo) / 1000 || 0.001;
      const range = el("input", { type: "range", min: lo, max: hi, step, "data-param": p.name, "data-index": k });
      const num = el("input", { type: "number", min: lo, max: hi, step, "data-param": p.name, "data-index": k });
      const set = (v, from) => {
        let x = Number(v);
        if (!Number.isFinite(x)) return;
        x = Math.min(hi, Math.max(lo, x));
        if (from !== range) range.value = x;
        if (from !== num) num.value = x;
        if (p.list) { tpl.values[p.name] = tpl.values[p.name] || p.default.slice(); tpl.values[p.name][k] = x; }
        else tpl.values[p.name] = x;
        redraw();
      };
      range.addEventListener("input", () => set(range.value, range));
      num.addEventListener("change", () => set(num.value, num));
      box.append(el("div", { class: "param" }, el("label", { text: `${label} (${p.kind}, ${+lo.toPrecision(4)} to ${+hi.toPrecision(4)})` }), range, " ", num));
    });
  }
}

// Values from the server's answer (or the defaults) into the sliders, then a redraw.
function setValues(values) {
  tpl.values = {};
  for (const p of tpl.info.parameters) {
    const v = values[p.name] !== undefined ? values[p.name] : (p.list ? p.default : p.default[0]);
    tpl.values[p.name] = Array.isArray(v) ? v.slice() : v;
  }
  for (const input of document.querySelectorAll("#params input")) {
    const v = tpl.values[input.dataset.param];
    input.value = Array.isArray(v) ? v[Number(input.dataset.index)] : v;
  }
  redraw();
}

// One request in flight at a time; changes made meanwhile are sent when it returns.
async function redraw() {
  if (tpl.inflight) { tpl.dirty = true; return; }
  tpl.inflight = true;
  const t0 = performance.now();
  try {
    const r = await api("/api/draw", { id: tpl.id, values: tpl.values });
    showDrawing(r);
    showError("");
    document.body.dataset.roundTripMs = String(performance.now() - t0);
  } catch (e) { showError(e.message); }
  tpl.inflight = false;
  tpl.draws += 1;
  document.body.dataset.draws = String(tpl.draws);
  if (tpl.dirty) { tpl.dirty = false; redraw(); }
}

function showDrawing(r) {
  const box = $("#pattern");
  box.innerHTML = r.svg.replace(/^<\?xml[^>]*>\s*/, "");
  // Scale to the box: the file's pixel size becomes the view box.
  const svg = box.querySelector("svg");
  if (svg) {
    svg.setAttribute("viewBox", `0 0 ${parseFloat(svg.getAttribute("width"))} ${parseFloat(svg.getAttribute("height"))}`);
    svg.removeAttribute("width");
    svg.removeAttribute("height");
  }
  const warn = $("#intersection");
  warn.hidden = !r.self_intersecting;
  warn.textContent = r.self_intersecting ? `Panel "${r.self_intersecting}" intersects itself: this design would not be sampled or draped.` : "";
  if (r.self_intersecting) {
    for (const t of box.querySelectorAll("text")) {
      if (t.textContent === r.self_intersecting) {
        let p = t.previousElementSibling;
        while (p && p.tagName.toLowerCase() !== "path") p = p.previousElementSibling;
        if (p) { p.setAttribute("stroke", "red"); p.setAttribute("stroke-width", "4"); p.setAttribute("data-self-intersecting", "1"); }
      }
    }
  }
  const c = $("#constraints");
  c.innerHTML = "";
  if (!r.constraints.length) { c.textContent = "none"; return; }
  const table = el("table", {}, el("tr", {}, el("th", { text: "constraint" }), el("th", { text: "panel" }), el("th", { text: "edges" }),
    el("th", { text: "measured cm" }), el("th", { text: "target cm" }), el("th", { text: "scale" })));
  for (const k of r.constraints) {
    for (const it of k.items) {
      table.append(el("tr", {}, el("td", { text: k.name }), el("td", { text: it.panel }), el("td", { text: it.edges.join(",") }),
        el("td", { text: it.length_cm == null ? "-" : it.length_cm.toFixed(2) }),
        el("td", { text: k.target_cm == null ? "-" : k.target_cm.toFixed(2) }),
        el("td", { text: it.scale.toFixed(4), class: Math.abs(it.scale - 1) > 1e-9 ? "changed" : "" })));
    }
  }
  c.append(table);
}

async function randomDesign() {
  tpl.seed = Number($("#seed").value) || 0;
  try {
    const r = await api("/api/random", { id: tpl.id, seed: tpl.seed, index: tpl.index });
    tpl.index += 1;
    $("#design-name").textContent = `${r.name} (design ${tpl.index} of seed ${tpl.seed})`;
    setValues(r.values);
  } catch (e) { showError(e.message); }
}

async function downloadSpec() {
  try {
    const r = await fetch("/api/spec", { method: "POST", body: JSON.stringify({ id: tpl.id, values: tpl.values }) });
    if (!r.ok) throw new Error((await r.json()).error);
    const url = URL.createObjectURL(await r.blob());
    const a = el("a", { href: url, download: `${tpl.info.name}_specification.json` });
    document.body.append(a);
    a.click();
    a.remove();
    URL.revokeObjectURL(url);
  } catch (e) { showError(e.message); }
}

// ---------------------------------------------------------------- drape

function drapeBox() {
  return el("div", { class: "box", id: "drape" },
    el("h3", { text: "Drape" }),
    el("label", { text: "resolution " }),
    el("select", { id: "resolution" }, el("option", { value: "3", text: "3 cm (coarse)" }), el("option", { value: "2", text: "2 cm" }),
      el("option", { value: "1.25", text: "1.25 cm (dataset default)" })), " ",
    el("label", { text: "fabric " }), el("select", { id: "fabric" }, el("option", { value: "", text: "default material" })), " ",
    el("label", { text: "body " }), el("select", { id: "body", onchange: bodyForm }, el("option", { value: "default", text: "our default body" }),
      el("option", { value: "measurements", text: "our body, measured" })),
    el("div", { id: "body-form", hidden: "" }),
    el("div", {}, el("button", { id: "btn-drape", text: "Drape", onclick: startDrape }), " ",
      el("button", { id: "btn-cancel", text: "Cancel", disabled: "", onclick: cancelDrape }), " ",
      el("span", { id: "drape-progress" })),
    el("ul", { id: "drape-flags" }),
    el("label", {}, el("input", { type: "checkbox", id: "show-body", checked: "", onchange: (e) => tpl.viewer && tpl.viewer.setVisible("body", e.target.checked) }), " body"),
    el("canvas", { id: "drape-view", class: "view3d", width: "640", height: "420" }));
}

async function fillDrapeChoices(objs) {
  try {
    const f = await api("/api/fabrics");
    for (const x of f.fabrics) $("#fabric").append(el("option", { value: x.name, text: `${x.name}: ${x.description}` }));
    const b = await api("/api/bodies");
    tpl.bodyFields = b.measurements;
    for (const o of objs || []) $("#body").append(el("option", { value: `obj:${o}`, text: o }));
  } catch (e) { showError(e.message); }
}

function bodyForm() {
  const form = $("#body-form");
  form.innerHTML = "";
  form.hidden = $("#body").value !== "measurements";
  if (form.hidden) return;
  form.append(el("select", { id: "body-sex" }, el("option", { value: "female", text: "female" }), el("option", { value: "male", text: "male" })));
  for (const f of tpl.bodyFields || []) {
    const num = el("input", { type: "number", value: f.default, "data-body": f.name, style: "width:6em" });
    const range = el("input", { type: "range", min: f.range[0], max: f.range[1], step: "0.5", value: f.default });
    range.addEventListener("input", () => { num.value = range.value; });
    num.addEventListener("change", () => { range.value = num.value; });
    form.append(el("div", { class: "param" }, el("label", { text: `${f.name} (cm)` }), range, " ", num));
  }
}

function drapeBody() {
  const v = $("#body").value;
  if (v === "default") return { kind: "default" };
  if (v.startsWith("obj:")) return { kind: "obj", path: v.slice(4) };
  const values = { sex: $("#body-sex").value };
  for (const i of document.querySelectorAll("#body-form input[data-body]")) values[i.dataset.body] = Number(i.value);
  return { kind: "measurements", values };
}

async function startDrape() {
  const flags = $("#drape-flags");
  flags.innerHTML = "";
  try {
    const r = await api("/api/drape", { id: tpl.id, values: tpl.values, resolution_cm: Number($("#resolution").value),
      fabric: $("#fabric").value, body: drapeBody() });
    tpl.job = r.job;
    $("#btn-cancel").disabled = false;
    $("#btn-drape").disabled = true;
    document.body.dataset.drape = "running";
    const es = new EventSource(`/api/drape/${r.job}/events`);
    es.onmessage = (m) => onDrapeEvent(JSON.parse(m.data), es);
    es.onerror = () => es.close();
  } catch (e) { showError(e.message); }
}

async function onDrapeEvent(ev, es) {
  const p = $("#drape-progress");
  const s = ev.seconds != null ? ` (${ev.seconds.toFixed(1)} s)` : "";
  if (ev.stage === "assemble") p.textContent = "assembling the panels...";
  else if (ev.stage === "sewing") p.textContent = `sewing: step ${ev.step}, largest gap ${ev.gap_cm.toFixed(2)} cm${s}`;
  else if (ev.stage === "drape") p.textContent = `draping: step ${ev.step}, ${(100 * ev.moving_fraction).toFixed(1)} % of nodes moving${s}`;
  if (!["done", "error", "cancelled"].includes(ev.stage)) return;
  es.close();
  $("#btn-cancel").disabled = true;
  $("#btn-drape").disabled = false;
  if (ev.stage === "error") { p.textContent = "failed"; showError(ev.message); document.body.dataset.drape = "error"; return; }
  if (ev.stage === "cancelled") { p.textContent = "cancelled"; document.body.dataset.drape = "cancelled"; return; }
  p.textContent = `done: ${ev.nodes} nodes, ${ev.sewing_steps} sewing + ${ev.steps} drape steps${s}`;
  const flags = $("#drape-flags");
  if (!ev.failures.length) flags.append(el("li", { text: "no failure flag" }));
  for (const f of ev.failures) {
    const li = el("li", { class: "flag", text: `${f.reason}: ${f.measure} = ${f.value.toFixed(4)} (threshold ${f.threshold}) ` });
    const where = (ev.regions || {})[f.reason] || [];
    if (where.length) {
      // The region the check measured, in magenta on the garment.
      li.append(el("label", {}, el("input", { type: "checkbox", "data-region": f.reason,
        onchange: (e) => tpl.viewer && tpl.viewer.highlight("garment", e.target.checked ? where : []) }), ` show where (${where.length} nodes)`));
    }
    flags.append(li);
  }
  if (ev.has_mesh) {
    const m = await api(`/api/drape/${tpl.job}/mesh`);
    if (!tpl.viewer) tpl.viewer = new Viewer($("#drape-view"));
    tpl.viewer.setMeshes([{ name: "garment", ...m.garment }, { name: "body", ...m.body, visible: $("#show-body").checked }]);
  }
  document.body.dataset.drape = "done";
}

async function cancelDrape() {
  if (tpl.job) await api(`/api/drape/${tpl.job}/cancel`, {}).catch((e) => showError(e.message));
}

// ---------------------------------------------------------------- datasets

async function datasetsPage(d, query) {
  const view = $("#view");
  view.innerHTML = "";
  const all = await api("/api/datasets");
  if (!all.datasets.length) { view.textContent = "No dataset: start the studio with --dataset DIR."; return; }
  const picker = el("div", { class: "box" });
  for (const x of all.datasets) picker.append(el("a", { href: `#/datasets/${x.id}`, text: `${x.name} (${x.garments} garments)` }), " ");
  view.append(picker);
  const ds = all.datasets[Number(d) || 0];
  if (ds.error) view.append(el("div", { class: "error", text: ds.error }));
  const q = new URLSearchParams(query || "");
  const filters = el("div", { class: "box filters" },
    el("label", { text: "template " }), el("select", { id: "f-template" }, el("option", { value: "", text: "all" })),
    el("label", { text: "flag " }), el("select", { id: "f-flag" }, el("option", { value: "", text: "any" })),
    el("label", {}, el("input", { type: "checkbox", id: "f-clean" }), " clean only"),
    el("label", { text: "name " }), el("input", { id: "f-q", type: "search", value: q.get("q") || "" }),
    el("span", { id: "total" }));
  const progress = el("div", { class: "box", id: "farm-progress", hidden: "" });
  const grid = el("div", { class: "grid", id: "grid" });
  const pager = el("div", { class: "box" }, el("button", { id: "prev", text: "previous" }), " ", el("span", { id: "page" }), " ", el("button", { id: "next", text: "next" }));
  view.append(progress, filters, grid, pager);
  const apply = (page) => {
    const p = new URLSearchParams();
    for (const [k, id] of [["template", "#f-template"], ["flag", "#f-flag"], ["q", "#f-q"]]) if ($(id).value) p.set(k, $(id).value);
    if ($("#f-clean").checked) p.set("clean", "true");
    p.set("page", String(page));
    location.hash = `#/datasets/${ds.id}?${p}`;
  };
  $("#f-clean").checked = q.get("clean") === "true";
  for (const id of ["#f-template", "#f-flag", "#f-clean"]) $(id).addEventListener("change", () => apply(1));
  $("#f-q").addEventListener("change", () => apply(1));
  const page = Number(q.get("page")) || 1;
  $("#prev").onclick = () => apply(Math.max(1, page - 1));
  $("#next").onclick = () => apply(page + 1);
  const r = await api(`/api/datasets/${ds.id}/garments?${q}`);
  for (const t of r.templates) $("#f-template").append(el("option", { value: t, text: t }));
  for (const f of r.flags) $("#f-flag").append(el("option", { value: f, text: f }));
  $("#f-template").value = q.get("template") || "";
  $("#f-flag").value = q.get("flag") || "";
  $("#total").textContent = `${r.total} garments`;
  $("#page").textContent = `page ${r.page} of ${r.pages}`;
  for (const g of r.items) {
    const card = el("a", { class: "card" + (g.flags.length ? " failed" : ""), href: `#/garment/${ds.id}/${encodeURIComponent(g.name)}`, "data-name": g.name },
      g.front ? el("img", { src: g.front, alt: g.name, loading: "lazy" }) : el("div", { class: "no-render", text: "not rendered yet" }),
      el("div", { text: g.name }));
    for (const f of g.flags) card.append(el("span", { class: "flag", text: f }));
    grid.append(card);
  }
  document.body.dataset.gridTotal = String(r.total);
  if (ds.farm) showProgress(ds.id);
}

async function showProgress(d) {
  const box = $("#farm-progress");
  if (!box) return;
  try {
    const r = await api(`/api/datasets/${d}/progress`);
    if (!r.farm) return;
    box.hidden = false;
    const s = r.status;
    const rows = s.stages.map((c) => el("tr", {}, ...[c.stage, c.done, c.leased, c.ready, c.waiting, c.retrying, c.dead, c.skipped].map((x) => el("td", { text: String(x) }))));
    box.innerHTML = "";
    box.append(el("div", { text: `run ${s.dataset}: ${r.done}/${r.total} tasks, ${s.throughput.toFixed(2)} tasks/s, ETA ${Math.round(s.eta_seconds)} s, ${r.dead} dead letters, ${s.workers} workers${s.complete ? " (complete)" : ""}` }),
      el("table", {}, el("tr", {}, ...["stage", "done", "leased", "ready", "waiting", "retrying", "dead", "skipped"].map((x) => el("th", { text: x }))), ...rows));
    if (!s.complete) setTimeout(() => { if (location.hash.startsWith(`#/datasets/${d}`)) showProgress(d); }, 2000);
  } catch (e) { showError(e.message); }
}

async function garmentPage(d, name) {
  const view = $("#view");
  view.innerHTML = "";
  const g = await api(`/api/datasets/${d}/garment/${encodeURIComponent(name)}`);
  view.append(el("h2", { text: g.name }), el("div", { text: `template ${g.template}` }));
  const flags = el("div", { class: "box", id: "garment-flags" }, el("h3", { text: "Flags" }));
  if (!g.flags.length) flags.append(el("div", { text: "clean" }));
  const failures = (g.sim_stats && g.sim_stats.failures) || [];
  for (const f of g.flags) {
    const measured = failures.filter((x) => x.reason === f).map((x) => ` ${x.measure} = ${Number(x.value).toFixed(4)} (threshold ${x.threshold})`).join(";");
    flags.append(el("div", { class: "flag", text: f + measured }));
  }
  const renders = el("div", { class: "box renders" });
  for (const k of ["pattern", "front", "back"]) if (g[k]) renders.append(el("img", { src: g[k], alt: k }));
  const stats = el("div", { class: "box" }, el("h3", { text: "Stats" }));
  if (g.sim_stats) {
    const s = g.sim_stats;
    const rows = [["outcome", s.outcome], ["vertices", s.vertices], ["steps", s.steps], ["sewing steps", s.sewing_steps],
      ["wall time s", s.wall_time_s], ["body", s.body], ["fabric", s.fabric && (s.fabric.preset || JSON.stringify(s.fabric))]];
    const t = el("table", {});
    for (const [k, v] of rows) if (v !== undefined && v !== null) t.append(el("tr", {}, el("td", { text: k }), el("td", { text: String(v) })));
    for (const [k, v] of Object.entries(s.measures || {})) t.append(el("tr", {}, el("td", { text: k }), el("td", { text: String(v) })));
    stats.append(t);
  } else stats.append(el("div", { text: "not draped (yet)" }));
  if (g.body) stats.append(el("div", { text: `body: ${JSON.stringify(g.body)}` }));
  const files = el("div", { class: "box" }, el("h3", { text: "Files" }));
  for (const f of g.files) files.append(el("div", {}, el("a", { href: f.url, text: f.name })));
  const v3 = el("div", { class: "box" }, el("h3", { text: "3D" }));
  if (g.sim || g.scan) {
    const pick = el("select", { id: "mesh-kind" });
    if (g.sim) pick.append(el("option", { value: "sim", text: "simulated mesh" }));
    if (g.scan) pick.append(el("option", { value: "scan", text: "scan imitation" }));
    const bodyBox = el("input", { type: "checkbox", id: "show-body", checked: "" });
    const canvas = el("canvas", { class: "view3d", id: "garment-view", width: "640", height: "420" });
    v3.append(pick, " ", el("label", {}, bodyBox, " body"), canvas);
    let viewer = null;
    const load = async () => {
      const [m, b] = await Promise.all([api(`/api/datasets/${d}/mesh/${encodeURIComponent(name)}/${pick.value}`),
        api(`/api/datasets/${d}/mesh/${encodeURIComponent(name)}/body`)]);
      if (!viewer) viewer = new Viewer(canvas);
      viewer.setMeshes([{ name: "garment", ...m }, { name: "body", ...b, visible: bodyBox.checked }]);
      document.body.dataset.meshShown = pick.value;
    };
    pick.onchange = load;
    bodyBox.onchange = () => viewer && viewer.setVisible("body", bodyBox.checked);
    setTimeout(() => load().catch((e) => showError(e.message)), 0);
  } else v3.append(el("div", { text: "no mesh yet" }));
  view.append(flags, renders, v3, stats, files);
}

// ---------------------------------------------------------------- routing

async function route() {
  showError("");
  const hash = location.hash || "#/templates";
  const [path, query] = hash.slice(1).split("?");
  const parts = path.split("/").filter(Boolean).map(decodeURIComponent);
  try {
    if (parts[0] === "datasets") await datasetsPage(parts[1], query);
    else if (parts[0] === "garment") await garmentPage(parts[1], parts[2]);
    else await templatesPage(parts[1]);
  } catch (e) { showError(e.message); }
  document.body.dataset.page = parts[0] || "templates";
}

window.addEventListener("hashchange", route);
route();
