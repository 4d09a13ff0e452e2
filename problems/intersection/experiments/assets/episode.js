const D = JSON.parse(document.getElementById("data").textContent);
const G = D.geometry;
const VIEW = { x0: -50, x1: 50, y0: -28, y1: 16 };  // metres shown
const ACTION_NAMES = { "2": "accelerate", "0": "maintain", "-2": "brake", "-4": "brake hard" };
const F = D.time.length;
const canvas = document.getElementById("scene");
const ctx = canvas.getContext("2d");
const k = canvas.width / (VIEW.x1 - VIEW.x0);
const px = (x) => (x - VIEW.x0) * k;
const py = (y) => (VIEW.y1 - y) * k;
const num = (x, d = 2) => (x === null || x === undefined || Number.isNaN(x) ? "-" : Number(x).toFixed(d));
let frame = 0, timer = null;

function footprint(x, y, theta) {  // theta: radians clockwise from north
  const fx = Math.sin(theta), fy = Math.cos(theta), lx = -fy, ly = fx;
  const hl = G.car_length / 2, hw = G.car_width / 2;
  return [[x + hl * fx + hw * lx, y + hl * fy + hw * ly], [x + hl * fx - hw * lx, y + hl * fy - hw * ly],
          [x - hl * fx - hw * lx, y - hl * fy - hw * ly], [x - hl * fx + hw * lx, y - hl * fy + hw * ly]];
}

function polygon(points, fill) {
  ctx.beginPath();
  points.forEach(([x, y], i) => (i ? ctx.lineTo(px(x), py(y)) : ctx.moveTo(px(x), py(y))));
  ctx.closePath(); ctx.fillStyle = fill; ctx.fill();
}

function roads() {
  const lane = G.lane_width;
  ctx.fillStyle = "#e6ede1"; ctx.fillRect(0, 0, canvas.width, canvas.height);
  ctx.fillStyle = "#c9cccf";
  ctx.fillRect(px(VIEW.x0), py(lane), (VIEW.x1 - VIEW.x0) * k, 2 * lane * k);  // main road
  ctx.fillRect(px(-lane), py(-lane), 2 * lane * k, (-lane - VIEW.y0) * k);       // minor road
  ctx.strokeStyle = "#e0b400"; ctx.lineWidth = 1.5; ctx.setLineDash([8, 8]);
  ctx.beginPath(); ctx.moveTo(px(VIEW.x0), py(0)); ctx.lineTo(px(-lane), py(0));
  ctx.moveTo(px(lane), py(0)); ctx.lineTo(px(VIEW.x1), py(0));
  ctx.moveTo(px(0), py(VIEW.y0)); ctx.lineTo(px(0), py(-lane)); ctx.stroke();
  ctx.setLineDash([]); ctx.strokeStyle = "#ffffff"; ctx.lineWidth = 3;
  ctx.beginPath(); ctx.moveTo(px(-lane), py(-G.junction_half)); ctx.lineTo(px(lane), py(-G.junction_half)); ctx.stroke();
  ctx.strokeStyle = "#d62728"; ctx.lineWidth = 1.2; ctx.setLineDash([2, 4]); ctx.beginPath();
  D.ego_path.forEach(([x, y], i) => (i ? ctx.lineTo(px(x), py(y)) : ctx.moveTo(px(x), py(y))));
  ctx.stroke(); ctx.setLineDash([]);
  for (const b of D.buildings || []) polygon(b, "#4d4d4d");
}

function sightLines(f) {  // from the sensor (front bumper) past each building's corner nearest the junction
  const hl = G.car_length / 2, th = D.ego.theta[f];
  const sx = D.ego.x[f] + hl * Math.sin(th), sy = D.ego.y[f] + hl * Math.cos(th);
  ctx.strokeStyle = "#ff8c00"; ctx.lineWidth = 1; ctx.setLineDash([6, 4]); ctx.beginPath();
  for (const b of D.buildings || []) {
    const [cx, cy] = b.reduce((m, p) => (Math.hypot(p[0], p[1]) < Math.hypot(m[0], m[1]) ? p : m));
    if (cy <= sy) continue;
    const t = (VIEW.y1 - sy) / (cy - sy);
    ctx.moveTo(px(sx), py(sy)); ctx.lineTo(px(sx + t * (cx - sx)), py(VIEW.y1));
  }
  ctx.stroke(); ctx.setLineDash([]);
}

function carsAt(f) {
  const out = [];
  for (const [id, t] of Object.entries(D.cars)) {
    const i = t.frames.indexOf(f);
    if (i >= 0) out.push({ id, x: t.x[i], y: t.y[i], theta: t.theta[i], v: t.v[i] });
  }
  return out;
}

function ellipse(mx, my, cov) {  // the 2-sigma ellipse of a 2x2 covariance [xx, xy, yx, yy] (m^2)
  const a = cov[0], b = cov[1], c = cov[3];
  const mid = (a + c) / 2, r = Math.sqrt(Math.max(0, ((a - c) / 2) ** 2 + b * b));
  const l1 = Math.max(mid + r, 0), l2 = Math.max(mid - r, 0);
  const angle = Math.atan2(l1 - a, b || 1e-12);  // direction of the major axis
  const rx = Math.max(2 * Math.sqrt(l1) * k, 1.5), ry = Math.max(2 * Math.sqrt(l2) * k, 1.5);
  ctx.beginPath(); ctx.ellipse(px(mx), py(my), rx, ry, b === 0 ? (a >= c ? 0 : Math.PI / 2) : -angle, 0, 2 * Math.PI);
  ctx.fillStyle = "rgba(36, 88, 198, 0.18)"; ctx.fill(); ctx.strokeStyle = "#2458c6"; ctx.lineWidth = 1; ctx.stroke();
}

function draw() {
  roads();
  for (const c of carsAt(frame)) polygon(footprint(c.x, c.y, c.theta), "#727272");
  const e = D.ego;
  polygon(footprint(e.x[frame], e.y[frame], e.theta[frame]), "#d62728");
  sightLines(frame);
  if (document.getElementById("show-observations").checked) {
    ctx.fillStyle = "#ff8c00";
    for (const row of D.observations[frame] || []) { ctx.beginPath(); ctx.arc(px(row[0]), py(row[1]), 2.5, 0, 2 * Math.PI); ctx.fill(); }
  }
  const beliefs = D.beliefs ? D.beliefs[frame] : null;
  if (beliefs && document.getElementById("show-belief").checked) {
    ctx.font = "11px system-ui, sans-serif"; ctx.textAlign = "center";
    for (const t of Object.values(beliefs)) {
      if (!t.mean) continue;
      const mx = t.mean[0], my = t.mean[3];
      if (t.phantom) {  // a car the ego cannot see yet, at the edge of its view
        ctx.strokeStyle = "#ff8c00"; ctx.lineWidth = 1.5; ctx.strokeRect(px(mx) - 5, py(my) - 5, 10, 10);
        ctx.fillStyle = "#ff8c00"; ctx.fillText("phantom", px(mx), py(my) - 10); continue;
      }
      if (t.cov) ellipse(mx, my, t.cov);
      ctx.strokeStyle = "#2458c6"; ctx.lineWidth = 1.5; ctx.beginPath();
      ctx.moveTo(px(mx) - 4, py(my) - 4); ctx.lineTo(px(mx) + 4, py(my) + 4);
      ctx.moveTo(px(mx) + 4, py(my) - 4); ctx.lineTo(px(mx) - 4, py(my) + 4); ctx.stroke();
      if (t.modes) { ctx.fillStyle = "#2458c6"; ctx.fillText("CA " + num(t.modes[t.modes.length - 1]), px(mx), py(my) - 10); }
    }
  }
  ctx.fillStyle = "#1d2330"; ctx.font = "13px system-ui, sans-serif"; ctx.textAlign = "left";
  ctx.fillText("t = " + num(D.time[frame]) + " s", 8, 18);
}

function row(table, cells, cls) {
  const tr = document.createElement("tr"); if (cls) tr.className = cls;
  for (const c of cells) { const td = document.createElement("td"); if (c instanceof Node) td.appendChild(c); else td.textContent = c; tr.appendChild(td); }
  table.appendChild(tr); return tr;
}

function panels() {
  const e = D.ego, last = frame === F - 1, action = last ? null : D.actions[frame];
  const state = document.getElementById("state"); state.textContent = "";
  row(state, ["time", num(D.time[frame]) + " s"]);
  row(state, ["ego s", num(e.s[frame]) + " m along its path"]);
  row(state, ["ego v", num(e.v[frame]) + " m/s"]);
  row(state, ["cars measured", String((D.observed[frame] || []).length)]);
  if (last) {
    const m = D.metrics || {};
    row(state, ["outcome", m.collision ? "collision" : m.success ? "crossed" : m.timeout ? "timeout" : "-"]);
    row(state, ["time to cross", num(m.time_to_cross) + " s"]);
  } else {
    row(state, ["action next", num(action, 0) + " m/s\u00b2 (" + (ACTION_NAMES[String(action)] || "?") + ")"]);
    row(state, ["reward", num(D.rewards[frame])]);
  }
  const body = document.querySelector("#decision tbody"); body.textContent = "";
  const d = D.decisions && !last ? D.decisions[frame] : null;
  const note = document.getElementById("decision-note");
  if (d) {
    const total = d.n.reduce((s, x) => s + x, 0) || 1;
    d.action.forEach((a, i) => {
      const bar = document.createElement("span"); bar.className = "nbar";
      const fill = document.createElement("span"); fill.style.width = (100 * d.n[i] / total).toFixed(1) + "%"; bar.appendChild(fill);
      row(body, [num(a, 0) + " " + (ACTION_NAMES[String(a)] || ""), String(d.n[i]), bar, num(d.q[i], 1)], a === action ? "chosen" : "");
    });
    note.textContent = "the planner's root: visits n and value q per action; bold: the action taken";
  } else {
    note.textContent = last ? "the episode is over" : "this policy reports no Q values";
  }
  const tracks = document.querySelector("#tracks tbody"); tracks.textContent = "";
  const beliefs = D.beliefs ? D.beliefs[frame] : {};
  for (const [id, t] of Object.entries(beliefs || {})) {
    const sx = t.cov ? Math.sqrt(Math.max(t.cov[0], 0)) : null, sy = t.cov ? Math.sqrt(Math.max(t.cov[3], 0)) : null;
    const speed = t.mean ? Math.hypot(t.mean[1], t.mean[4]) : null;
    row(tracks, [id, num(sx), num(sy), num(speed), t.modes ? num(t.modes[t.modes.length - 1]) : "-"]);
  }
  document.getElementById("frame-label").textContent = "step " + frame + " / " + (F - 1);
  document.getElementById("frame").value = String(frame);
}

function show(f) { frame = Math.max(0, Math.min(F - 1, f)); draw(); panels(); }
function pause() { if (timer !== null) { clearInterval(timer); timer = null; } document.getElementById("play").textContent = "Play"; }
function play() {
  if (frame >= F - 1) show(0);
  const speed = Number(document.getElementById("speed").value);
  timer = setInterval(() => { show(frame + 1); if (frame >= F - 1) pause(); }, 1000 * D.dt / speed);
  document.getElementById("play").textContent = "Pause";
}

document.getElementById("frame").max = String(F - 1);
document.getElementById("frame").addEventListener("input", (ev) => { pause(); show(Number(ev.target.value)); });
document.getElementById("prev").addEventListener("click", () => { pause(); show(frame - 1); });
document.getElementById("next").addEventListener("click", () => { pause(); show(frame + 1); });
document.getElementById("play").addEventListener("click", () => (timer === null ? play() : pause()));
document.getElementById("speed").addEventListener("change", () => { if (timer !== null) { pause(); play(); } });
document.getElementById("show-belief").addEventListener("change", draw);
document.getElementById("show-observations").addEventListener("change", draw);
document.addEventListener("keydown", (ev) => {
  if (ev.target.tagName === "INPUT" && ev.target.type !== "range" && ev.target.type !== "checkbox") return;
  if (ev.key === "ArrowRight") { pause(); show(frame + 1); ev.preventDefault(); }
  else if (ev.key === "ArrowLeft") { pause(); show(frame - 1); ev.preventDefault(); }
  else if (ev.key === " ") { timer === null ? play() : pause(); ev.preventDefault(); }
});
const m = D.metrics || {};
document.getElementById("summary").textContent = D.turn + " turn, seed " + D.seed + ", density " +
  (D.config && D.config.density) + " veh/s \u00b7 " + (F - 1) + " steps of " + D.dt + " s \u00b7 " +
  (m.collision ? "collision" : m.success ? "crossed" : m.timeout ? "timeout" : "running") +
  (m.time_to_cross !== undefined ? " at " + num(m.time_to_cross) + " s" : "");
show(0);
