// photonfarm's dashboard: one page, no build step. State arrives by server-sent events
// (/api/events); actions are fetch() calls carrying the session's CSRF token.
"use strict";

const state = { session: null, jobs: [], workers: [], previews: {}, sweep: null };
const $ = (sel) => document.querySelector(sel);

function esc(s) {
  return String(s ?? "").replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" }[c]));
}
function secs(s) {
  if (!(s >= 0)) return "–";
  if (s < 60) return s.toFixed(1) + " s";
  const m = Math.floor(s / 60);
  return m < 60 ? `${m} min ${Math.round(s % 60)} s` : `${Math.floor(m / 60)} h ${m % 60} min`;
}
function ago(unix) {
  if (!unix) return "–";
  const d = Date.now() / 1000 - unix;
  return d < 1 ? "now" : d < 120 ? `${Math.round(d)} s ago` : `${Math.round(d / 60)} min ago`;
}
function num(n) {
  return n >= 1e9 ? (n / 1e9).toFixed(2) + " G" : n >= 1e6 ? (n / 1e6).toFixed(2) + " M" : n >= 1e4 ? (n / 1e3).toFixed(1) + " k" : String(n);
}
const baseName = (n) => String(n ?? "").split("/").pop();
const terminal = (s) => s === "done" || s === "failed" || s === "cancelled";
const running = (s) => s === "preparing" || s === "rendering";

function toast(msg) {
  const t = document.createElement("div");
  t.className = "toast";
  t.textContent = msg;
  document.body.appendChild(t);
  setTimeout(() => t.remove(), 5000);
}

async function act(path, body) {
  const r = await fetch(path, {
    method: "POST",
    headers: { "content-type": "application/json", "x-csrf-token": state.session?.csrf ?? "" },
    body: JSON.stringify(body ?? {}),
    credentials: "same-origin",
  });
  if (!r.ok) toast((await r.json().catch(() => ({}))).error ?? `${r.status} ${r.statusText}`);
  return r.ok;
}

function progress(j) {
  let done, total, label;
  if (j.iterations_total > 1 || j.time_budget_seconds > 0) {
    done = j.iterations_done;
    total = j.iterations_total;
    label = total ? `${done}/${total} iterations` : `${done} iterations`;
    if (j.time_budget_seconds > 0) {
      const spent = j.time_budget_seconds - j.seconds_left;
      done = spent;
      total = j.time_budget_seconds;
      if (!terminal(j.state)) label += `, ${secs(j.seconds_left)} left`;
    }
  } else {
    done = j.tiles_done;
    total = j.tiles_total;
    label = total ? `${done}/${total} tiles` : j.state === "queued" ? "waiting" : j.state === "preparing" ? "light pass" : "";
  }
  if (j.state === "done") done = total = 1;
  const pct = total > 0 ? Math.min(100, (100 * done) / total) : 0;
  return `<span class="bar"><div style="width:${pct.toFixed(1)}%"></div></span><span class="muted">${esc(label)}</span>`;
}

function canCancel(j) {
  const s = state.session;
  return !terminal(j.state) && s && (s.role === "admin" || (s.role === "submitter" && s.name === j.owner));
}

function jobActions(j) {
  let a = "";
  if (canCancel(j)) a += `<button class="danger" data-action="cancel" data-job="${j.id}">cancel</button> `;
  if (j.has_image || (running(j.state) && j.iterations_done > 0))
    a += `<a href="/api/jobs/${j.id}/image.exr">EXR</a> <a href="/api/jobs/${j.id}/image.png" target="_blank">PNG</a>`;
  return a;
}

function priorityCell(j) {
  if (state.session?.role !== "admin" || terminal(j.state)) return esc(j.priority);
  return `<button data-action="prio" data-job="${j.id}" data-delta="-1" title="lower">−</button> ${esc(j.priority)} <button data-action="prio" data-job="${j.id}" data-delta="1" title="higher">+</button>`;
}

const phaseTitle = (p) => ["prepare", "ship", "render"].filter((k) => p?.[k] != null).map((k) => `${k} ${secs(p[k])}`).join(", ");

function renderJobs() {
  if (!state.jobs.length) return `<h2>Jobs</h2><p class="muted">No jobs yet. Queue one with <code>photonfarm submit scene.json</code>.</p>`;
  const rows = state.jobs.map((j) => `<tr data-job-row="${j.id}">
      <td><a href="#/job/${j.id}">${j.id}</a></td>
      <td><a href="#/job/${j.id}" title="${esc(j.name)}">${esc(baseName(j.name))}</a></td>
      <td><span class="state ${esc(j.state)}">${esc(j.state)}</span></td>
      <td>${priorityCell(j)}</td>
      <td>${esc(j.integrator || "–")}</td>
      <td>${progress(j)}</td>
      <td title="${esc(phaseTitle(j.phase_seconds))}">${secs(j.phase_seconds?.total)}</td>
      <td class="muted">${esc(j.owner || "–")}</td>
      <td>${jobActions(j)}</td></tr>`).join("");
  return `<h2>Jobs</h2><table><thead><tr><th>id</th><th>scene</th><th>state</th><th>priority</th><th>integrator</th>
    <th>progress</th><th>time</th><th>owner</th><th></th></tr></thead><tbody>${rows}</tbody></table>`;
}

function phaseChart(p) {
  const parts = ["prepare", "ship", "render"].map((k) => [k, p?.[k] ?? 0]).filter(([, v]) => v > 0);
  if (!parts.length) return `<p class="muted">No phases yet.</p>`;
  const max = Math.max(...parts.map(([, v]) => v), p.total ?? 0);
  const colours = { prepare: "#f0b429", ship: "#a371f7", render: "#58a6ff", total: "#8b93a1" };
  const all = p.total ? [...parts, ["total", p.total]] : parts;
  const bars = all.map(([k, v], i) => {
    const w = Math.max(1, (300 * v) / max);
    return `<text x="0" y="${i * 22 + 14}">${k}</text><rect x="64" y="${i * 22 + 3}" width="${w}" height="14" fill="${colours[k]}" rx="2"></rect>
      <text x="${70 + w}" y="${i * 22 + 14}">${secs(v)}</text>`;
  }).join("");
  return `<svg width="460" height="${all.length * 22 + 4}" id="phase-chart">${bars}</svg>`;
}

function renderJob(id) {
  const j = state.jobs.find((x) => String(x.id) === id);
  if (!j) return `<p class="muted">No job ${esc(id)}.</p>`;
  const p = j.phase_seconds ?? {};
  const work = p.work ?? {};
  const figures = [
    ["integrator", j.integrator || "–"], ["owner", j.owner || "–"], ["priority", j.priority],
    ["progress", "bar"], ["created", new Date(j.created_unix * 1000).toLocaleString()],
    ["merge radius", j.radius > 0 ? j.radius.toPrecision(3) : null],
    [p.records?.kind || "records", p.records ? num(p.records.count) : null],
    ["camera rays", work.camera_rays != null ? num(work.camera_rays) : null],
    ["shadow rays", work.shadow_rays != null ? num(work.shadow_rays) : null],
    ["bounce rays", work.bounce_rays != null ? num(work.bounce_rays) : null],
    ["photon lookups", work.photon_lookups ? num(work.photon_lookups) : null],
    ["samples", work.samples != null ? num(work.samples) : null],
    ["tile failures", p.tile_failures], ["worker utilisation", p.utilisation != null ? (100 * p.utilisation).toFixed(0) + " %" : null],
  ].filter(([, v]) => v !== null && v !== undefined)
    .map(([k, v]) => `<dt>${esc(k)}</dt><dd>${k === "progress" ? progress(j) : esc(v)}</dd>`).join("");
  const byWorker = Object.entries(p.tiles_by_worker ?? {}).map(([w, n]) => `<dt>${esc(w)}</dt><dd>${n} tiles</dd>`).join("");
  const effects = (Array.isArray(j.effects) ? j.effects : []).map((e) =>
    `<span class="${e.enabled ? "on" : "off"}" title="${esc(e.reason)}">${e.enabled ? "✓" : "–"} ${esc(e.effect)}</span>`).join("");
  return `<h2 title="${esc(j.name)}">Job ${j.id}: ${esc(baseName(j.name))} <span class="state ${esc(j.state)}" id="job-state">${esc(j.state)}</span></h2>
    <div class="job">
      <div><div class="frame"><img id="job-image" alt="the job's image"></div>
        <p id="image-note" class="muted"></p><p>${jobActions(j)}</p></div>
      <div>
        ${j.error ? `<h3>Failure</h3><pre class="error" id="job-error">${esc(j.error)}</pre>` : ""}
        <dl>${figures}</dl>
        <h3>Time per phase</h3>${phaseChart(p)}
        <h3>Effects simulated</h3><div class="chips">${effects || '<span class="muted">not analysed yet</span>'}</div>
        ${byWorker ? `<h3>Tiles by worker</h3><dl>${byWorker}</dl>` : ""}
      </div>
    </div>`;
}

// The job page's image: the preview while the job runs (pushed versions), then its output.
let shownImage = "";
function updateImage(id) {
  const img = $("#job-image");
  if (!img) return;
  const j = state.jobs.find((x) => String(x.id) === id);
  let src = "", note = "";
  const v = state.previews[id];
  if (j && v != null && !terminal(j.state)) {
    src = `/api/jobs/${id}/preview.png?v=${v}`;
    note = j.iterations_done > 0 ? `after ${j.iterations_done} iterations` : "tiles as they finish";
  } else if (j && j.has_image) {
    src = `/api/jobs/${id}/image.png?final=${j.updated_unix}`;
    note = j.state === "cancelled" ? "as it was when cancelled" : "final image";
  } else if (j) {
    note = j.state === "queued" ? "queued" : j.state === "failed" ? "no image" : "waiting for the first tiles";
  }
  if (src && src !== shownImage) {
    shownImage = src;
    img.src = src;
  }
  const n = $("#image-note");
  if (n) n.textContent = note;
}

function renderWorkers() {
  if (!state.workers.length) return `<h2>Workers</h2><p class="muted">No workers. Start one with <code>photonfarm worker --join COORDINATOR</code>.</p>`;
  const rows = state.workers.map((w) => `<tr data-worker="${esc(w.address)}">
      <td>${esc(w.address)}</td><td><span class="state ${esc(w.state)}">${esc(w.state)}</span></td>
      <td>${w.cores}</td><td>${w.tiles_done}</td><td>${w.failures}</td><td>${ago(w.last_seen_unix)}</td>
      <td>${w.current_job != null ? `<a href="#/job/${w.current_job}">job ${w.current_job}</a>` : "–"}</td>
      <td class="muted">${w.joined ? "joined" : "--workers"}</td><td class="muted">${esc(w.version)}</td>
      <td class="muted">${esc(w.error)}</td></tr>`).join("");
  return `<h2>Workers</h2><table><thead><tr><th>address</th><th>state</th><th>cores</th><th>tiles</th><th>failures</th>
    <th>last heartbeat</th><th>current job</th><th>how</th><th>version</th><th>why</th></tr></thead><tbody>${rows}</tbody></table>`;
}

// A sweep's CSV (photonfarm sweep) as time against error, with its Pareto front.
function parseCsv(text) {
  const lines = text.trim().split(/\r?\n/);
  const head = lines.shift().split(",");
  return lines.map((l) => Object.fromEntries(l.split(",").map((v, i) => [head[i], v])));
}
function paretoSvg(rows) {
  const pts = rows.map((r) => ({ t: +r.total_s, e: +r.rmse, r })).filter((p) => p.t > 0 && p.e > 0);
  if (!pts.length) return `<p class="muted">No rows with total_s and rmse.</p>`;
  const [W, H, L, B] = [720, 420, 60, 40];
  const lx = (v) => Math.log10(v), xs = pts.map((p) => lx(p.t)), ys = pts.map((p) => lx(p.e));
  const [x0, x1, y0, y1] = [Math.min(...xs), Math.max(...xs), Math.min(...ys), Math.max(...ys)];
  const sx = (v) => L + ((lx(v) - x0) / (x1 - x0 || 1)) * (W - L - 20);
  const sy = (v) => H - B - ((lx(v) - y0) / (y1 - y0 || 1)) * (H - B - 20);
  const sorted = [...pts].sort((a, b) => a.t - b.t || a.e - b.e);
  const front = [];
  for (const p of sorted) if (!front.length || p.e < front[front.length - 1].e) front.push(p);
  const dots = pts.map((p) => `<circle cx="${sx(p.t)}" cy="${sy(p.e)}" r="${front.includes(p) ? 5 : 3.5}"
      fill="${front.includes(p) ? "#f0b429" : "#58a6ff"}"><title>${esc(`config ${p.r.config} ${p.r.integrator ?? ""}: ${p.t.toFixed(2)} s, RMSE ${p.e.toFixed(4)} (photons ${p.r.photons}, spp ${p.r.spp}, gather ${p.r.gather_rays})`)}</title></circle>`).join("");
  const line = front.map((p, i) => `${i ? "L" : "M"}${sx(p.t)},${sy(p.e)}`).join(" ");
  const ticks = (a, b) => { const t = []; for (let e = Math.floor(a); e <= Math.ceil(b); e++) for (const m of [1, 2, 5]) { const v = m * 10 ** e; if (lx(v) >= a - 1e-9 && lx(v) <= b + 1e-9) t.push(v); } return t; };
  const xt = ticks(x0, x1).map((v) => `<text x="${sx(v)}" y="${H - B + 16}" text-anchor="middle">${v}</text>`).join("");
  const yt = ticks(y0, y1).map((v) => `<text x="${L - 6}" y="${sy(v) + 4}" text-anchor="end">${v}</text>`).join("");
  return `<svg width="${W}" height="${H}" id="pareto"><rect x="${L}" y="10" width="${W - L - 20}" height="${H - B - 10}" fill="#1e2127"></rect>
    ${xt}${yt}<path d="${line}" stroke="#f0b429" fill="none" stroke-width="1.5"></path>${dots}
    <text x="${W / 2}" y="${H - 4}" text-anchor="middle">total seconds (log)</text>
    <text x="12" y="${H / 2}" transform="rotate(-90 12 ${H / 2})" text-anchor="middle">RMSE (log)</text></svg>
    <p class="muted">${pts.length} runs; ${front.length} on the Pareto front (yellow): no other run is both faster and more accurate.</p>`;
}
function renderSweep() {
  return `<h2>Sweep</h2><p class="muted">Open a <code>sweep.csv</code> written by <code>photonfarm sweep</code> to see what accuracy costs in time.</p>
    <input type="file" id="sweep-file" accept=".csv,text/csv"><div id="sweep-plot">${state.sweep ? paretoSvg(state.sweep) : ""}</div>`;
}

function render() {
  const route = location.hash.replace(/^#\/?/, "").split("/");
  document.querySelectorAll("nav a").forEach((a) => a.classList.toggle("on", a.dataset.nav === (route[0] || "jobs") || (route[0] === "job" && a.dataset.nav === "jobs")));
  const main = $("#main");
  if (route[0] === "job") {
    main.innerHTML = renderJob(route[1]);
    shownImage = "";
    updateImage(route[1]);
  } else if (route[0] === "workers") main.innerHTML = renderWorkers();
  else if (route[0] === "sweep") main.innerHTML = renderSweep();
  else main.innerHTML = renderJobs();
}

// Re-render without rebuilding the job page's image (so it does not flicker).
function refresh() {
  const route = location.hash.replace(/^#\/?/, "").split("/");
  if (route[0] === "sweep") return;
  if (route[0] === "job") {
    const img = $("#job-image");
    const keep = img && img.getAttribute("src");
    const main = $("#main");
    main.innerHTML = renderJob(route[1]);
    const fresh = $("#job-image");
    if (fresh && keep) fresh.src = keep;
    updateImage(route[1]);
  } else render();
}

document.addEventListener("click", async (e) => {
  const b = e.target.closest("button[data-action]");
  if (!b) return;
  const id = b.dataset.job;
  if (b.dataset.action === "cancel") await act(`/api/jobs/${id}/cancel`);
  if (b.dataset.action === "prio") {
    const j = state.jobs.find((x) => String(x.id) === id);
    if (j) await act(`/api/jobs/${id}/priority`, { priority: j.priority + Number(b.dataset.delta) });
  }
});
document.addEventListener("change", async (e) => {
  if (e.target.id !== "sweep-file" || !e.target.files[0]) return;
  state.sweep = parseCsv(await e.target.files[0].text());
  $("#sweep-plot").innerHTML = paretoSvg(state.sweep);
});
$("#logout").addEventListener("click", async () => {
  await act("/logout");
  location.href = "/login";
});
window.addEventListener("hashchange", render);

async function start() {
  const r = await fetch("/api/session", { credentials: "same-origin" });
  if (r.status === 401) return (location.href = "/login");
  state.session = await r.json();
  $("#who").textContent = `${state.session.name || "anonymous"} · ${state.session.role}`;
  const es = new EventSource("/api/events");
  es.addEventListener("open", () => $("#live").classList.add("on"));
  es.addEventListener("error", () => $("#live").classList.remove("on"));
  es.addEventListener("jobs", (e) => { state.jobs = JSON.parse(e.data); refresh(); });
  es.addEventListener("workers", (e) => { state.workers = JSON.parse(e.data); if (location.hash.startsWith("#/workers")) refresh(); });
  es.addEventListener("previews", (e) => {
    state.previews = JSON.parse(e.data);
    const route = location.hash.replace(/^#\/?/, "").split("/");
    if (route[0] === "job") updateImage(route[1]);
  });
  render();
}
start();
