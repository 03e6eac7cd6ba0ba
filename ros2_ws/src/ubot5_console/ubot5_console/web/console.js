// The operator console page: one WebSocket to the console node, live drawing, and the
// operator's requests. Every value shown carries its stream's health from the node
// (ok / stale / missing / bad); the page also goes stale itself when updates stop arriving.

import { ForceView } from './force_view.js';
import { MapView } from './map_view.js';
import { TimePlot } from './time_plot.js';

const $ = (id) => document.getElementById(id);
const JOINT_COLORS = ['#2563eb', '#dc2626', '#16a34a', '#9333ea', '#ea580c', '#0891b2',
  '#be185d', '#65a30d', '#854d0e', '#4b5563', '#0d9488', '#7c3aed'];
const LABELS = {
  grid: 'grid', potential: 'potential', path: 'path', start: 'start', goals: 'goals',
  pose: 'odom', currents: 'currents', temperatures: 'temperatures', navigator: 'navigator',
  left_wrench: 'left wrench', right_wrench: 'right wrench', left_compliance: 'left compliance',
  right_compliance: 'right compliance', left_tare: 'left tare', right_tare: 'right tare',
};

const S = {
  hello: null,
  state: null,
  lastStateAt: 0,          // performance.now() of the last state message
  grid: null,
  potential: null,
  path: null,
  grasp: null,
  graspDrawn: null,
  rows: [],                // [t_s, {f, i, T}] for the plots
  last: {},                // last good value of each stream, shown greyed when stale
  socket: null,
  connected: false,
  nextId: 1,
  pending: new Map(),
  dirty: true,
  stats: { states: 0, stateArrivals: [], latencyMs: [], poseAgeMs: [], renderMs: [],
    maxGapMs: 0, messages: 0 },
};

const gridView = new MapView($('grid-canvas'), 'grid', onMapClick);
const potentialView = new MapView($('potential-canvas'), 'potential', onMapClick);
const forceView = new ForceView($('force-canvas'));
const forcePlot = new TimePlot($('force-plot'), { minSpan: 2, floorZero: true });
const currentPlot = new TimePlot($('current-plot'), { minSpan: 0.2 });
const temperaturePlot = new TimePlot($('temperature-plot'), { minSpan: 2 });

// -- connection -------------------------------------------------------------------------
function connect() {
  const scheme = location.protocol === 'https:' ? 'wss' : 'ws';
  const socket = new WebSocket(`${scheme}://${location.host}/ws`);
  S.socket = socket;
  socket.onopen = () => { S.connected = true; S.rows = []; S.dirty = true; };
  socket.onmessage = (event) => receive(JSON.parse(event.data));
  socket.onclose = () => {
    S.connected = false;
    S.dirty = true;
    for (const [id, p] of S.pending) finishRequest(id, false, `${p.label}: connection lost`);
    setTimeout(connect, 1000);
  };
}

function receive(msg) {
  S.stats.messages += 1;
  switch (msg.type) {
    case 'hello':
      S.hello = msg;
      for (const el of document.querySelectorAll('.window-s')) {
        el.textContent = msg.history_window_s;
      }
      for (const p of [forcePlot, currentPlot, temperaturePlot]) p.windowS = msg.history_window_s;
      break;
    case 'state':
      onState(msg);
      // Flow control: the node sends at most two states ahead of what the page handled.
      if (S.socket.readyState === WebSocket.OPEN) S.socket.send(JSON.stringify({ ack: msg.seq }));
      break;
    case 'grid':
      S.grid = msg;
      gridView.setGrid(msg);
      potentialView.setGrid(msg);
      fillGridForm(msg);
      break;
    case 'potential':
      S.potential = msg;
      potentialView.setPotential(msg);
      break;
    case 'path': S.path = msg; break;
    case 'samples': {
      S.rows.push(...msg.rows);
      const keep = (S.hello ? S.hello.history_window_s : 30) + 2;
      const tEnd = S.rows.length ? S.rows[S.rows.length - 1][0] : 0;
      let cut = 0;
      while (cut < S.rows.length && S.rows[cut][0] < tEnd - keep) cut++;
      if (cut) S.rows.splice(0, cut);
      break;
    }
    case 'grasp': S.grasp = msg; break;
    case 'reply': finishRequest(msg.id, msg.ok, msg.message); break;
    default: break;
  }
  S.dirty = true;
}

function onState(msg) {
  const now = performance.now();
  if (S.lastStateAt) S.stats.maxGapMs = Math.max(S.stats.maxGapMs, now - S.lastStateAt);
  S.lastStateAt = now;
  S.state = msg;
  S.stats.states += 1;
  S.stats.stateArrivals.push(now);
  const latency = Date.now() - 1000 * msg.t;
  S.stats.latencyMs.push(latency);
  const pose = msg.health.pose;
  S.stats.poseAgeMs.push(pose && pose.state === 'ok' ? latency + 1000 * pose.age_s : null);
  for (const list of [S.stats.stateArrivals, S.stats.latencyMs, S.stats.poseAgeMs]) {
    if (list.length > 6000) list.splice(0, list.length - 6000);
  }
  for (const [key, value] of Object.entries(msg.values)) S.last[key] = value;
}

function connectionHealth() {
  if (!S.connected) return { state: 'bad', text: 'disconnected: reconnecting…' };
  if (!S.state) return { state: 'missing', text: 'connected, waiting for data' };
  const period = 1000 / (S.hello ? S.hello.update_rate_hz : 10);
  const gap = performance.now() - S.lastStateAt;
  if (gap > Math.max(1000, 5 * period)) {
    return { state: 'stale', text: `stale: no update for ${(gap / 1000).toFixed(1)} s` };
  }
  return { state: 'ok', text: 'live' };
}

function measuredRateHz() {
  const arrivals = S.stats.stateArrivals;
  const now = performance.now();
  let n = 0;
  for (let k = arrivals.length - 1; k >= 0 && arrivals[k] > now - 2000; k--) n++;
  return n / 2;
}

// -- requests ---------------------------------------------------------------------------
function request(cmd, fields, label, button) {
  if (!S.connected) { log(false, `${label}: not connected`); return; }
  const id = String(S.nextId++);
  S.pending.set(id, { label, button });
  if (button) button.dataset.busy = '1';
  S.socket.send(JSON.stringify({ id, cmd, ...fields }));
  log(null, `${label}…`, id);
  S.dirty = true;
}

function finishRequest(id, ok, message) {
  const p = S.pending.get(id);
  if (p && p.button) delete p.button.dataset.busy;
  S.pending.delete(id);
  log(ok, message, id);
  S.dirty = true;
}

function log(ok, text, id = null) {
  const list = $('log');
  let item = id ? list.querySelector(`li[data-id="${id}"]`) : null;
  if (!item) {
    item = document.createElement('li');
    if (id) item.dataset.id = id;
    list.prepend(item);
    while (list.children.length > 60) list.lastChild.remove();
  }
  item.className = ok === null ? '' : (ok ? 'ok' : 'bad');
  item.textContent = `${new Date().toLocaleTimeString()}  ${text}`;
}

function onMapClick(world) {
  if (!world) { log(false, 'click outside the grid (or no grid yet)'); return; }
  const [x, y] = world.map((v) => Math.round(v * 1000) / 1000);
  const mode = document.querySelector('input[name=click-mode]:checked').value;
  if (mode === 'start') {
    request('set_start', { x_m: x, y_m: y }, `start at (${x}, ${y}) m`);
  } else if (mode === 'only_goal') {
    request('set_goals', { goals: [[x, y]] }, `the only goal at (${x}, ${y}) m`);
  } else {
    request('add_goal', { x_m: x, y_m: y }, `goal added at (${x}, ${y}) m`);
  }
}

let gridFormTouched = false;
function fillGridForm(grid) {
  if (gridFormTouched || grid.invalid) return;
  const form = $('grid-form');
  form.size_x_m.value = +(grid.width * grid.resolution_m).toFixed(4);
  form.size_y_m.value = +(grid.height * grid.resolution_m).toFixed(4);
  form.resolution_m.value = +grid.resolution_m.toFixed(5);
  form.origin_x_m.value = +grid.origin[0].toFixed(4);
  form.origin_y_m.value = +grid.origin[1].toFixed(4);
}

function numberField(form, name) { return Number(form[name].value); }

function wireControls() {
  $('run').onclick = (e) => request('run', {}, 'Run (navigator/start)', e.target);
  $('stop').onclick = (e) => request('stop', {}, 'Stop (navigator/stop)', e.target);
  $('planner-reset').onclick = (e) => request('planner_reset', {}, 'planner reset', e.target);
  $('tare-left').onclick = (e) => request('tare', { arm: 'left' }, 'tare left arm', e.target);
  $('tare-right').onclick = (e) => request('tare', { arm: 'right' }, 'tare right arm', e.target);
  const gridForm = $('grid-form');
  gridForm.addEventListener('input', () => { gridFormTouched = true; });
  gridForm.onsubmit = (e) => {
    e.preventDefault();
    const f = gridForm;
    const fields = {};
    for (const n of ['size_x_m', 'size_y_m', 'resolution_m', 'origin_x_m', 'origin_y_m']) {
      fields[n] = numberField(f, n);
    }
    gridFormTouched = false;
    request('configure_grid', fields,
      `grid ${fields.size_x_m} x ${fields.size_y_m} m at ${fields.resolution_m} m`);
  };
  const graspForm = $('grasp-form');
  graspForm.onsubmit = (e) => {
    e.preventDefault();
    const f = graspForm;
    request('grasp_start', {
      use_object_center: f.use_object_center.checked,
      object_center: [numberField(f, 'cx'), numberField(f, 'cy'), numberField(f, 'cz')],
      object_height_m: numberField(f, 'object_height_m'),
      max_probes: numberField(f, 'max_probes'),
      squeeze_force_n: numberField(f, 'squeeze_force_n'),
      lift_height_m: numberField(f, 'lift_height_m'),
    }, 'grasp', $('grasp-start'));
  };
  $('grasp-cancel').onclick = (e) => request('grasp_cancel', {}, 'cancel grasp', e.target);
  $('joint-group').onchange = () => { S.dirty = true; };
}

// -- drawing ----------------------------------------------------------------------------
function health(key) {
  const h = S.state && S.state.health[key];
  return h || { state: 'missing', age_s: null, reason: 'no data from the console yet' };
}

function fmtAge(s) {
  if (s === null || s === undefined) return '';
  return s < 1 ? `${Math.round(1000 * s)} ms` : `${s.toFixed(1)} s`;
}

// Only touch the DOM where something changed: style and layout work is what costs a
// browser on a busy machine.
function setText(el, text) { if (el.textContent !== text) el.textContent = text; }
function setClass(el, name) { if (el.className !== name) el.className = name; }
function setAttr(el, key, value) { if (el.getAttribute(key) !== value) el.setAttribute(key, value); }

function updateBadge(span, key) {
  const h = health(key);
  const label = LABELS[key] || key;
  let text;
  if (h.state === 'ok') text = `${label} ✓`;
  else if (h.state === 'stale') text = `${label} stale ${fmtAge(h.age_s)}`;
  else if (h.state === 'bad') text = `${label} bad`;
  else text = `${label}: no data`;
  setClass(span, `badge ${h.state}`);
  if (span.dataset.state !== h.state) span.dataset.state = h.state;
  // The age of an ok stream changes every update: it goes in the tooltip, not the badge.
  setAttr(span, 'title', h.state === 'ok' ? `${label}: ok, last sample ${fmtAge(h.age_s)} old`
    : h.reason);
  setText(span, text);
}

function drawHealth() {
  for (const box of document.querySelectorAll('.health[data-streams]')) {
    const keys = box.dataset.streams.split(' ');
    if (box.children.length !== keys.length) {
      box.replaceChildren(...keys.map((key) => {
        const span = document.createElement('span');
        span.dataset.stream = key;
        return span;
      }));
    }
    keys.forEach((key, i) => updateBadge(box.children[i], key));
  }
}

// The value to draw for a stream: current when ok, the last good one (greyed) when stale,
// nothing when bad or missing.
function shown(key) {
  const h = health(key);
  if (h.state === 'ok') return { value: S.state.values[key], ok: true, state: 'ok' };
  if (h.state === 'stale' && key in S.last) return { value: S.last[key], ok: false, state: 'stale' };
  return { value: null, ok: false, state: h.state };
}

function mapNote() {
  const g = health('grid');
  const topic = S.hello ? S.hello.topics.grid : 'planner/grid';
  if (g.state === 'missing') return `no grid on ${topic} (is the planner running?)`;
  if (g.state === 'bad') return `grid not shown: ${g.reason}`;
  if (g.state === 'stale') return `planner offline: the grid may be out of date`;
  const p = health('pose');
  if (p.state !== 'ok') return `robot pose ${p.state}: ${p.reason}`;
  return '';
}

function drawMaps() {
  const pose = shown('pose');
  const start = shown('start');
  const goals = shown('goals');
  const pathOk = health('path').state === 'ok';
  const path = S.path && !S.path.invalid ? S.path.points : null;
  const scene = {
    pose: pose.value, poseOk: pose.ok, start: start.value, startOk: start.ok,
    goals: goals.value, goalsOk: goals.ok, path, pathOk, note: mapNote(),
  };
  const pot = health('potential');
  const potNote = pot.state === 'ok' ? scene.note : `potential ${pot.state}: ${pot.reason}`;
  const key = JSON.stringify([scene.pose, scene.poseOk, scene.start, scene.startOk, scene.goals,
    scene.goalsOk, pathOk, scene.note, potNote]);
  if (key !== S.mapKey || S.path !== S.mapPath || S.grid !== S.mapGrid
      || S.potential !== S.mapPotential) {
    S.mapKey = key; S.mapPath = S.path; S.mapGrid = S.grid; S.mapPotential = S.potential;
    gridView.draw(scene);
    potentialView.draw({ ...scene, note: potNote });
  }
  setText($('potential-range'), S.potential && !S.potential.invalid && pot.state === 'ok'
    ? `(log10(1 − φ), ${S.potential.min.toPrecision(3)} … ${S.potential.max.toPrecision(3)})`
    : '');
  const info = [];
  if (S.grid && !S.grid.invalid) {
    const g = S.grid;
    info.push(`${g.width} × ${g.height} cells of ${g.resolution_m.toFixed(3)} m in '${g.frame_id}'`,
      `${g.counts.sensed_obstacle} sensed obstacle cells`);
  }
  if (pose.value) {
    const p = pose.value;
    info.push(`robot (${p.x.toFixed(2)}, ${p.y.toFixed(2)}) m, heading ${(p.yaw * 180 / Math.PI).toFixed(0)}°` +
      `${pose.ok ? '' : ' (stale)'}`);
  }
  if (goals.value) info.push(`${goals.value.length} goal(s)`);
  setText($('map-info'), info.join(' · '));
}

function drawArms() {
  const arms = {};
  for (const arm of ['left', 'right']) {
    const w = shown(`${arm}_wrench`);
    arms[arm] = w.value ? { ...w.value, state: w.state } : { state: w.state };
    setText($(`${arm}-force`), w.ok ? `${w.value.magnitude_n.toFixed(2)} N` : `— (${w.state})`);
    setClass($(`${arm}-force`), w.ok ? '' : 'stale-value');
    const c = shown(`${arm}_compliance`);
    setText($(`${arm}-compliance`), c.ok
      ? `${c.value.mode}${c.value.inputs_fresh ? '' : ' (inputs stale)'}`
      : `— (${c.state})`);
    const t = health(`${arm}_tare`);
    const tv = t.state === 'ok' ? S.state.values[`${arm}_tare`] : null;
    setText($(`${arm}-tare-state`), tv
      ? (tv.tared ? `tared${tv.settled ? ', settled' : ', not settled'}` : 'not tared')
      : `— (${t.state})`);
  }
  const key = JSON.stringify(arms);
  if (key !== S.forceKey) {
    S.forceKey = key;
    forceView.draw(arms);
  }
}

function jointSeries(column) {
  const names = (S.state && S.state.joint_names) || [];
  const group = $('joint-group').value;
  const series = [];
  names.forEach((name, index) => {
    const g = name.startsWith('left_arm') ? 'left_arm' : name.startsWith('right_arm') ? 'right_arm' : 'base';
    if (group !== 'all' && g !== group) return;
    series.push({ label: name.replace(/_joint$/, ''), color: JOINT_COLORS[index % JOINT_COLORS.length],
      get: (v) => (v[column] ? v[column][index] : null) });
  });
  return series;
}

const PLOT_PERIOD_MS = 200;  // a 30 s plot moves about a pixel per 70 ms

function drawPlots() {
  const now = performance.now();
  if (now - (S.plotDrawnAt || 0) < PLOT_PERIOD_MS) return;
  S.plotDrawnAt = now;
  const tNow = S.state ? S.state.t : Date.now() / 1000;
  const staleNote = (key) => {
    const h = health(key);
    return h.state === 'ok' ? '' : `${LABELS[key]} ${h.state}`;
  };
  forcePlot.draw(S.rows, [
    { label: 'left', color: '#7c3aed', get: (v) => v.f[0] },
    { label: 'right', color: '#0891b2', get: (v) => v.f[1] },
  ], tNow, [staleNote('left_wrench'), staleNote('right_wrench')].filter(Boolean).join(', '));
  const currents = jointSeries('i');
  currentPlot.draw(S.rows, currents, tNow, staleNote('currents'));
  temperaturePlot.draw(S.rows, jointSeries('T'), tNow, staleNote('temperatures'));
  const legend = $('joint-legend');
  const key = currents.map((s) => s.label).join(',');
  if (legend.dataset.key !== key) {
    legend.dataset.key = key;
    legend.replaceChildren(...currents.map((s) => {
      const span = document.createElement('span');
      span.innerHTML = `<i class="swatch" style="background:${s.color}"></i>`;
      span.append(s.label);
      return span;
    }));
  }
}

function vec(points) {
  if (!points || !points.length) return '';
  return points.map((p) => `(${p.map((v) => (v === null ? '?' : v.toFixed(3))).join(', ')})`)
    .join(' ');
}

function drawGrasp() {
  const g = S.grasp;
  const status = $('grasp-status');
  const available = S.state && S.state.services.grasp;
  if (!g) {
    setClass(status, `badge ${available ? 'ok' : 'missing'}`);
    setText(status, available ? 'idle (server ready)' : 'no grasp server');
    return;
  }
  setClass(status, `badge ${{ succeeded: 'ok', failed: 'bad', rejected: 'bad', cancelled: 'stale' }[g.status] || 'ok'}`);
  setText(status, g.status);
  if (S.graspDrawn === g) return;
  S.graspDrawn = g;
  const body = $('grasp-table').querySelector('tbody');
  const fmt = (v, d) => (v === null ? '—' : v.toFixed(d));
  body.replaceChildren(...g.rows.map((r) => {
    const tr = document.createElement('tr');
    for (const cell of [r.probe, r.phase, fmt(r.theta_1_deg, 1), fmt(r.theta_2_deg, 1),
      fmt(r.epsilon, 4), vec(r.contact_points), vec(r.contact_normals), vec(r.force_normals)]) {
      const td = document.createElement('td');
      td.textContent = cell;
      tr.append(td);
    }
    return tr;
  }));
  const r = g.result;
  $('grasp-result').textContent = r
    ? `${r.success ? 'grasped' : 'not grasped'}${r.reason ? `: ${r.reason}` : ''}; ε ${fmt(r.epsilon, 4)}, ` +
      `${r.probes_used} probes, lifted ${fmt(r.lifted_height_m, 3)} m`
    : (g.message || '');
}

function drawHeader() {
  const c = connectionHealth();
  const conn = $('connection');
  setClass(conn, `badge ${c.state}`);
  setText(conn, c.text);
  document.body.classList.toggle('connection-stale', c.state !== 'ok');
  const lat = S.stats.latencyMs.slice(-20).sort((a, b) => a - b);
  const p50 = lat.length ? lat[Math.floor(lat.length / 2)] : null;
  setText($('rate'), S.state
    ? `${measuredRateHz().toFixed(1)} Hz · latency ${p50 === null ? '?' : Math.max(0, p50).toFixed(0)} ms`
    : '');
  const nav = shown('navigator');
  const badgeEl = $('navigator-status');
  if (nav.value) {
    const v = nav.value;
    setClass(badgeEl, `badge ${nav.ok ? 'ok' : 'stale'}`);
    setText(badgeEl, `navigator: ${v.state}${nav.ok ? '' : ' (stale)'} · ${v.bumps} bumps · ` +
      `${v.distance_m === null ? '?' : v.distance_m.toFixed(2)} m · ${v.elapsed_s === null ? '?' : v.elapsed_s.toFixed(0)} s`);
    setAttr(badgeEl, 'title', v.message);
  } else {
    setClass(badgeEl, `badge ${nav.state}`);
    setText(badgeEl, `navigator: ${nav.state === 'missing' ? 'no status' : nav.state}`);
    setAttr(badgeEl, 'title', health('navigator').reason);
  }
  // Buttons of services that are not there are disabled, saying why.
  const services = S.state ? S.state.services : {};
  for (const button of document.querySelectorAll('button[data-service]')) {
    const name = button.dataset.service;
    const ready = S.connected && services[name] === true;
    let disabled = !ready || button.dataset.busy === '1';
    if (button.id === 'grasp-start' && S.grasp) {
      disabled ||= ['sending', 'active', 'cancelling'].includes(S.grasp.status);
    }
    if (button.id === 'grasp-cancel') disabled ||= !S.grasp || S.grasp.status !== 'active';
    if (button.disabled !== disabled) button.disabled = disabled;
    setAttr(button, 'title', ready ? name : `${name} is not available`);
  }
}

function render() {
  if (S.dirty) {
    const t0 = performance.now();
    S.dirty = false;
    drawHeader();
    drawHealth();
    drawMaps();
    drawArms();
    drawPlots();
    drawGrasp();
    S.stats.renderMs.push(performance.now() - t0);
    if (S.stats.renderMs.length > 6000) S.stats.renderMs.splice(0, 1000);
  }
  requestAnimationFrame(render);
}

// Tests and experiments read the page's view of things here.
window.ubot5Console = {
  get state() { return S.state; },
  get grid() { return S.grid; },
  get potential() { return S.potential; },
  get path() { return S.path; },
  get grasp() { return S.grasp; },
  get connected() { return S.connected; },
  rows: () => S.rows.length,
  stats: () => ({
    states: S.stats.states, messages: S.stats.messages, rateHz: measuredRateHz(),
    arrivalsMs: [...S.stats.stateArrivals], latencyMs: [...S.stats.latencyMs],
    poseAgeMs: [...S.stats.poseAgeMs], renderMs: [...S.stats.renderMs],
    maxGapMs: S.stats.maxGapMs,
  }),
  health: (key) => health(key),
  // Canvas position (CSS pixels, relative to the canvas) of a grid-frame point [m].
  canvasPoint: (x, y) => (gridView.geometry ? gridView.toCanvas(x, y) : null),
};

wireControls();
connect();
setInterval(() => { S.dirty = true; }, 250);  // ages and the connection badge keep moving
requestAnimationFrame(render);
