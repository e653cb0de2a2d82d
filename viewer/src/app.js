// The replay page: loads a CSV (?csv=URL or a file picked by the user), builds
// the scene, and drives it from the timeline. window.cotrackViewer exposes a
// small JSON state for scripts and tests (docs/viewer.md); the same JSON is
// mirrored into <pre id="state"> after every change.

import { RunData } from './run_data.js';
import { RunScene, AGENT_COLORS, IN_VIEW_COLOR, OUT_OF_VIEW_COLOR, TARGET_COLOR, ESTIMATE_COLOR } from './scene.js';

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);
const hex = (c) => `#${c.toString(16).padStart(6, '0')}`;
const fmt = (x, digits = 4) => (Number.isFinite(x) ? (Math.abs(x) >= 1e4 || (Math.abs(x) < 1e-2 && x !== 0) ? x.toExponential(digits - 1) : x.toFixed(digits - 1)) : '–');

let run = null, view = null, row = 0, file = '', playing = false, speed = 1, clock = 0, lastFrame = null;
let resolveReady;
const ready = new Promise((ok) => { resolveReady = ok; });

/** The page's state at the current row (what tests read). */
function state() {
  if (!run) return { file, loaded: false };
  const inView = Array.from({ length: run.agents }, (_, k) => run.inView(k, row));
  return {
    file, loaded: true, rows: run.rows, agents: run.agents, row, time: run.time[row],
    t_start: run.time[0], t_end: run.time[run.rows - 1], playing, speed,
    in_view: inView, visible_agents: inView.flatMap((v, k) => (v ? [k] : [])),
    trP: run.value('trP', row), status: run.status(row), assumptions: run.assumptions,
  };
}

/** Mirrors the state into <pre id="state"> for scripts that read the DOM. */
function publish() { $('state').textContent = JSON.stringify(state()); }

/** Fills the panel's table with the current row's facts. */
function facts() {
  const rowsOut = [['t', `${fmt(run.time[row], 4)} s`], ['row', `${row + 1} / ${run.rows}`]];
  for (const c of run.traceColumns) rowsOut.push([c.replace('trP', 'tr P').replace('nmpc_', 'NMPC '), `${fmt(run.value(c, row), 3)} m²`]);
  if (run.agents > 0) {
    const seen = state().visible_agents;
    rowsOut.push(['visible agents', seen.length ? seen.map((k) => `a${k}`).join(', ') : 'none']);
  }
  if (run.columns.has('status')) rowsOut.push(['NMPC status', run.status(row)]);
  if (run.columns.has('ray_dot')) {
    const dot = run.value('ray_dot', row);
    rowsOut.push(['ray dot', `${fmt(dot, 3)} (${fmt((Math.acos(Math.max(-1, Math.min(1, dot))) * 180) / Math.PI, 3)}°)`]);
  }
  if (run.columns.has('disturbance') && run.value('disturbance', row) > 0) rowsOut.push(['disturbance', 'applied']);
  $('facts').replaceChildren(...rowsOut.map(([k, v]) => {
    const tr = document.createElement('tr');
    tr.innerHTML = '<td></td><td></td>';
    tr.children[0].textContent = k;
    tr.children[1].textContent = v;
    return tr;
  }));
}

/** Fills the legend and the notes (the fallbacks used for missing columns). */
function legend(opts) {
  const items = [];
  for (let k = 0; k < run.agents; ++k) items.push([AGENT_COLORS[k % AGENT_COLORS.length], `a${k}: body, trail, ${run.hasMeasurements ? 'measurement rays' : 'sight ray while in view'}`]);
  if (run.agents > 0) items.push([IN_VIEW_COLOR, 'FOV cone, target in view'], [OUT_OF_VIEW_COLOR, 'FOV cone, target not in view'], [TARGET_COLOR, 'target and trail']);
  if (run.hasEstimate) items.push([ESTIMATE_COLOR, `estimate, ${opts.sigma}σ ellipsoid ×${opts.magnify}`]);
  $('legend').replaceChildren(...items.map(([c, text]) => {
    const li = document.createElement('li');
    li.innerHTML = '<i></i><span></span>';
    li.firstChild.style.background = hex(c);
    li.lastChild.textContent = text;
    return li;
  }));
  const notes = [...run.assumptions];
  if (run.agents === 0) notes.unshift('this CSV has no agent columns (a<k>_x): only its time series are shown');
  $('notes').textContent = notes.join('; ');
}

/** Plots every tr P column (log scale) with a cursor at the current time. */
function plot() {
  const c = $('plot'), g = c.getContext('2d');
  const w = (c.width = c.clientWidth || 600), h = (c.height = c.clientHeight || 60);
  g.clearRect(0, 0, w, h);
  const t0 = run.time[0], t1 = run.time[run.rows - 1] || t0 + 1;
  const x = (t) => ((t - t0) / (t1 - t0 || 1)) * (w - 130);
  const logs = run.traceColumns.map((n) => Array.from(run.columns.get(n), (v) => (v > 0 ? Math.log10(v) : NaN)));
  const finite = logs.flat().filter(Number.isFinite);
  const lo = Math.min(...finite), hi = Math.max(...finite);
  const y = (v) => h - 4 - ((v - lo) / (hi - lo || 1)) * (h - 8);
  const colors = ['#1e63d6', '#7aa7f0', '#c2185b', '#f48fb1'];
  logs.forEach((s, i) => {
    g.strokeStyle = colors[i % colors.length];
    g.beginPath();
    s.forEach((v, r) => { if (Number.isFinite(v)) g.lineTo(x(run.time[r]), y(v)); });
    g.stroke();
    g.fillStyle = colors[i % colors.length];
    g.fillText(run.traceColumns[i], w - 120, 10 + 11 * i);
  });
  if (finite.length) { g.fillStyle = '#5a6472'; g.fillText(`log₁₀ tr P from ${lo.toFixed(1)} to ${hi.toFixed(1)}`, 4, 10); }
  g.strokeStyle = '#1d2430';
  g.beginPath(); g.moveTo(x(run.time[row]), 0); g.lineTo(x(run.time[row]), h); g.stroke();
}

/** Shows row `r` everywhere: scene, panel, timeline, state. */
function setRow(r) {
  row = Math.max(0, Math.min(run.rows - 1, Math.round(r)));
  clock = run.time[row];
  view?.show(row);
  $('scrub').value = String(row);
  $('clock').textContent = `t = ${fmt(run.time[row], 4)} s`;
  facts();
  plot();
  publish();
}

/** Jumps to the row shown at time `t` [s] (the last row with time ≤ t). */
function seek(t) { setRow(run.rowAt(t)); }

/** Starts (from the beginning if at the end) or stops playback. */
function setPlaying(on) {
  playing = on && !!run;
  $('play').textContent = playing ? 'pause' : 'play';
  if (playing && row === run.rows - 1) setRow(0);
  lastFrame = null;
  publish();
}

/** Animation loop: advances the playback clock by wall time × speed and renders. */
function frame(now) {
  if (playing && run) {
    if (lastFrame !== null) {
      clock += ((now - lastFrame) / 1000) * speed;
      const r = run.rowAt(clock);
      if (r !== row) { const c = clock; setRow(r); clock = c; }
      if (row === run.rows - 1) setPlaying(false);
    }
    lastFrame = now;
  }
  view?.render();
  requestAnimationFrame(frame);
}

/** Replaces the current run by the CSV text `text` named `name`. */
function load(text, name) {
  const opts = { sigma: Number(params.get('sigma') ?? 3), magnify: Number(params.get('magnify') ?? 10) };
  run = new RunData(text, { fovDeg: Number(params.get('fov') ?? 60) });
  file = name;
  $('file').textContent = name;
  if (view) view.renderer.domElement.remove();
  view = run.agents > 0 || run.hasTarget ? new RunScene($('view'), run, opts) : null;
  document.body.classList.toggle('series-only', !view);
  $('scrub').max = String(run.rows - 1);
  legend(opts);
  const first = params.has('at') ? run.rowAt(Number(params.get('at'))) : 0;
  view?.frame(first);
  setRow(first);
}

$('play').addEventListener('click', () => setPlaying(!playing));
$('speed').addEventListener('change', (e) => { speed = Number(e.target.value); publish(); });
$('scrub').addEventListener('input', (e) => { setPlaying(false); setRow(Number(e.target.value)); });
$('file-input').addEventListener('change', async (e) => {
  const f = e.target.files[0];
  if (f) load(await f.text(), f.name);
});
window.addEventListener('resize', () => { if (view) { view.resize($('view')); setRow(row); } });

window.cotrackViewer = { state, seek, setRow, play: () => setPlaying(true), pause: () => setPlaying(false), ready };

(async () => {
  try {
    const url = params.get('csv');
    if (url) {
      const res = await fetch(url);
      if (!res.ok) throw new Error(`${url}: HTTP ${res.status}`);
      load(await res.text(), decodeURIComponent(url.split('/').pop()));
    } else {
      $('notes').textContent = 'no ?csv= given: open a CSV with the file picker';
    }
    document.documentElement.dataset.ready = '1';
    resolveReady(state());
  } catch (e) {
    $('notes').textContent = `cannot load: ${e.message}`;
    document.documentElement.dataset.error = e.message;
    resolveReady({ file, loaded: false, error: e.message });
  }
  requestAnimationFrame(frame);
})();
