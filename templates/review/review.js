// facefit review: the operator's page. Plain script, no libraries: the server compiles it
// into the binary, so nothing is fetched at run time.
//
// The server is the only source of truth: every edit is sent at once with the ETag of the
// version it was made on, and the page redraws from the state the server answers with. A
// stale edit (the file changed elsewhere) comes back 409 and is shown, never applied.
'use strict';

const TOKEN = new URLSearchParams(location.search).get('token') || '';
// How often the page asks whether a refit has finished: a refit of a 1-MP pair takes about
// 200 ms, so a slower poll would add most of its own period to what the operator waits for;
// a poll is one small JSON answer, asked only while a fit is under way.
const POLL_MS = 100;
// Mouse wheel sensitivity: one notch (100 units) zooms by about 16 %.
const WHEEL_ZOOM = 0.0015;
// Zoom range relative to "fit the photo in the panel".
const MIN_ZOOM = 0.5;
const MAX_ZOOM = 20;
// A press that moves less than this many screen pixels is a click, not a drag.
const DRAG_THRESHOLD = 2;
const VIEWS = ['front', 'side'];
// A re-detection asked for while another edit is on its way is asked again this long after.
// (A drop is saved and re-detected in one request, so it never waits for this.)
const REDETECT_DEBOUNCE_MS = 150;
// How long the points a re-detection moved stay highlighted.
const MOVED_HIGHLIGHT_MS = 1800;
// Arrow-key nudges are saved once the keys rest this long, as one edit.
const NUDGE_SAVE_MS = 400;
// Photo pixels per arrow press, and with Shift.
const NUDGE_PX = 1;
const NUDGE_SHIFT_PX = 10;
// Where the page remembers the auto re-detect toggle and each file's undo history.
const AUTO_KEY = 'facefit.review.autoRedetect';
const HISTORY_KEY = 'facefit.review.history:';
// Undo steps kept per file: enough for a long session, small in localStorage.
const HISTORY_LIMIT = 200;
// Zoom (relative to "fit") from which every pin shows its name: below it the names of 35
// points overlap into an unreadable blur, so only the selected and hovered pins show theirs.
const LABEL_ZOOM = 1.6;
let allLabels = false;

let subjectIndex = Number(new URLSearchParams(location.search).get('s') || 0);
let state = null;
let selected = null; // {id, view}
let undoStack = [];
let redoStack = [];
let busy = false; // an edit is on its way: further edits wait for its answer
let dragging = null;
let pollTimer = null;
let shownGeneration = -1;
let redetectTimer = null;
let nudge = null; // {id, view, before, timer}: arrow presses not yet saved
let movedKeys = new Set();
let movedTimer = null;
const panels = {};

function api(path, options = {}) {
  const headers = Object.assign({ 'X-Facefit-Token': TOKEN }, options.headers || {});
  return fetch(path, Object.assign({}, options, { headers })).then(async (r) => {
    let body = null;
    try { body = await r.json(); } catch (e) { body = { error: `HTTP ${r.status}` }; }
    return { ok: r.ok, status: r.status, body };
  });
}

function url(path) {
  return `${path}${path.includes('?') ? '&' : '?'}token=${encodeURIComponent(TOKEN)}`;
}

function say(text, kind = '') {
  const m = document.getElementById('message');
  m.textContent = text;
  m.className = kind;
}

// --- colours -------------------------------------------------------------------------
function colour(p) {
  if (p.source === 'manual') return 'var(--manual)';
  if (p.source === 'inferred') return 'var(--inferred)';
  if (p.source === 'truth') return '#ffffff';
  // auto: red (0) through yellow to green (1) by the detector's confidence
  const c = p.confidence == null ? 0 : p.confidence;
  return `hsl(${Math.round(120 * c)} 80% 45%)`;
}

function observationOf(p) {
  if (!p) return null;
  if (p.hidden) return { hidden: true, source: p.source };
  const o = { x: p.x, y: p.y, source: p.source };
  if (p.confidence != null) o.confidence = p.confidence;
  return o;
}

function findPoint(id, view) {
  return state && state.points.find((p) => p.id === id && p.view === view);
}

// --- panels: zoom and pan ------------------------------------------------------------
function setupPanel(view) {
  const viewport = document.getElementById(`viewport-${view}`);
  const panel = { view, viewport, img: viewport.querySelector('img'),
    guide: viewport.querySelector('.guide'), pins: new Map(), s: 1, tx: 0, ty: 0,
    width: 0, height: 0, fitted: false };
  panels[view] = panel;
  panel.img.addEventListener('load', () => { fitPanel(panel); });
  viewport.addEventListener('wheel', (e) => {
    e.preventDefault();
    const r = viewport.getBoundingClientRect();
    const mx = e.clientX - r.left;
    const my = e.clientY - r.top;
    const base = baseScale(panel);
    const s = Math.min(base * MAX_ZOOM, Math.max(base * MIN_ZOOM, panel.s * Math.exp(-e.deltaY * WHEEL_ZOOM)));
    const f = s / panel.s;
    panel.tx = mx - (mx - panel.tx) * f;
    panel.ty = my - (my - panel.ty) * f;
    panel.s = s;
    layout(panel);
  }, { passive: false });
  viewport.addEventListener('pointerdown', (e) => {
    if (e.target.closest('.pin')) return;
    const start = { x: e.clientX, y: e.clientY, tx: panel.tx, ty: panel.ty };
    viewport.setPointerCapture(e.pointerId);
    viewport.classList.add('panning');
    const move = (ev) => {
      panel.tx = start.tx + ev.clientX - start.x;
      panel.ty = start.ty + ev.clientY - start.y;
      layout(panel);
    };
    const up = () => {
      viewport.classList.remove('panning');
      viewport.removeEventListener('pointermove', move);
      viewport.removeEventListener('pointerup', up);
    };
    viewport.addEventListener('pointermove', move);
    viewport.addEventListener('pointerup', up);
  });
}

function baseScale(panel) {
  const r = panel.viewport.getBoundingClientRect();
  if (!panel.width || !panel.height) return 1;
  return Math.min(r.width / panel.width, r.height / panel.height);
}

function fitPanel(panel) {
  const r = panel.viewport.getBoundingClientRect();
  panel.s = baseScale(panel);
  panel.tx = (r.width - panel.width * panel.s) / 2;
  panel.ty = (r.height - panel.height * panel.s) / 2;
  panel.fitted = true;
  layout(panel);
}

function layout(panel) {
  panel.viewport.classList.toggle('labels', allLabels || panel.s >= LABEL_ZOOM * baseScale(panel));
  panel.img.style.width = `${panel.width}px`;
  panel.img.style.height = `${panel.height}px`;
  panel.img.style.transform = `translate(${panel.tx}px, ${panel.ty}px) scale(${panel.s})`;
  for (const [key, pin] of panel.pins) {
    const p = pin.point;
    const x = pin.dragX != null ? pin.dragX : p.x;
    const y = pin.dragY != null ? pin.dragY : p.y;
    pin.el.style.left = `${x * panel.s + panel.tx}px`;
    pin.el.style.top = `${y * panel.s + panel.ty}px`;
  }
  drawGuide();
}

// Image pixel coordinates (origin top-left, pixel centres at +0.5, as in the file) of a
// pointer event in a panel.
function toImage(panel, e) {
  const r = panel.viewport.getBoundingClientRect();
  return { x: (e.clientX - r.left - panel.tx) / panel.s, y: (e.clientY - r.top - panel.ty) / panel.s };
}

function clamp(v, lo, hi) { return Math.min(hi, Math.max(lo, v)); }

// --- pins ----------------------------------------------------------------------------
function drawPins() {
  for (const view of VIEWS) {
    const panel = panels[view];
    for (const pin of panel.pins.values()) pin.el.remove();
    panel.pins.clear();
    const info = state.views[view];
    panel.viewport.parentElement.hidden = !info;
    if (!info) continue;
    if (panel.width !== info.width || panel.height !== info.height) panel.fitted = false;
    panel.width = info.width;
    panel.height = info.height;
    for (const p of state.points) {
      if (p.view !== view || p.hidden) continue;
      const el = document.createElement('div');
      el.className = `pin ${p.source}`;
      el.dataset.id = p.id;
      el.dataset.view = p.view;
      el.dataset.source = p.source;
      el.title = `${p.id} (${view}, ${p.source}${p.confidence != null ? `, ${p.confidence.toFixed(2)}` : ''})`;
      el.innerHTML = '<span class="dot"></span><span class="label"></span>';
      el.querySelector('.dot').style.background = colour(p);
      el.querySelector('.label').textContent = p.id;
      if (selected && selected.id === p.id && selected.view === view) el.classList.add('selected');
      if (movedKeys.has(`${p.id}/${view}`)) el.classList.add('moved');
      const pin = { el, point: p, dragX: null, dragY: null };
      el.addEventListener('pointerdown', (e) => startDrag(panel, pin, e));
      panel.viewport.appendChild(el);
      panel.pins.set(`${p.id}/${view}`, pin);
    }
    if (!panel.fitted && panel.img.complete && panel.img.naturalWidth) fitPanel(panel);
    else layout(panel);
  }
}

function startDrag(panel, pin, e) {
  e.preventDefault();
  e.stopPropagation();
  select(pin.point.id, pin.point.view);
  if (busy) return;
  const start = { x: e.clientX, y: e.clientY };
  // Keep the grab offset, so the point does not jump to the cursor when picked up.
  const grab = toImage(panel, e);
  const offset = { x: grab.x - pin.point.x, y: grab.y - pin.point.y };
  let moved = false;
  pin.el.setPointerCapture(e.pointerId);
  pin.el.classList.add('dragging');
  dragging = pin;
  const move = (ev) => {
    if (Math.hypot(ev.clientX - start.x, ev.clientY - start.y) >= DRAG_THRESHOLD) moved = true;
    if (!moved) return;
    const q = toImage(panel, ev);
    pin.dragX = clamp(q.x - offset.x, 0, panel.width);
    pin.dragY = clamp(q.y - offset.y, 0, panel.height);
    layout(panel);
  };
  const up = () => {
    pin.el.removeEventListener('pointermove', move);
    pin.el.removeEventListener('pointerup', up);
    pin.el.classList.remove('dragging');
    dragging = null;
    if (moved && pin.dragX != null) {
      const p = pin.point;
      place(p.id, p.view, observationOf(p), { x: round(pin.dragX), y: round(pin.dragY), source: 'manual' });
    }
  };
  pin.el.addEventListener('pointermove', move);
  pin.el.addEventListener('pointerup', up);
}

// Hundredths of a pixel: finer than any operator places a point, and keeps the file tidy.
function round(v) { return Math.round(v * 100) / 100; }

// --- the list ------------------------------------------------------------------------
function drawList() {
  const ol = document.getElementById('points');
  ol.textContent = '';
  for (const p of state.points) {
    const li = document.createElement('li');
    li.dataset.id = p.id;
    li.dataset.view = p.view;
    li.className = p.hidden ? 'hidden' : '';
    if (selected && selected.id === p.id && selected.view === p.view) li.classList.add('selected');
    const score = p.hidden ? 'hidden' : (p.confidence != null ? p.confidence.toFixed(2) : p.source);
    li.innerHTML = '<i class="dot"></i><span class="name"></span><span class="view"></span><span class="score"></span>';
    li.querySelector('.dot').style.background = colour(p);
    li.querySelector('.name').textContent = p.id;
    li.querySelector('.view').textContent = p.view;
    li.querySelector('.score').textContent = p.hidden ? `hidden, ${p.source}` : score;
    li.addEventListener('click', () => select(p.id, p.view));
    ol.appendChild(li);
  }
  // Points a view shows but the file lacks, last: one click places each where the generic
  // face puts it through the points present, as a manual point ready to drag.
  for (const m of state.missing || []) {
    const li = document.createElement('li');
    li.className = 'missing';
    li.dataset.id = m.id;
    li.dataset.view = m.view;
    li.innerHTML = '<i class="dot"></i><span class="name"></span><span class="view"></span><button class="add">add</button>';
    li.querySelector('.name').textContent = m.id;
    li.querySelector('.view').textContent = m.view;
    li.querySelector('.add').title = `Add ${m.id} (${m.view}) where the model expects it, then drag it`;
    li.querySelector('.add').addEventListener('click', (e) => { e.stopPropagation(); addPoint(m); });
    ol.appendChild(li);
  }
}

function addPoint(m) {
  edit(m.id, m.view, null, { x: round(m.x), y: round(m.y), source: 'manual' })
    .then((ok) => { if (ok) select(m.id, m.view); });
}

function select(id, view) {
  selected = { id, view };
  for (const li of document.querySelectorAll('#points li')) {
    const on = li.dataset.id === id && li.dataset.view === view;
    li.classList.toggle('selected', on);
    if (on) li.scrollIntoView({ block: 'nearest' });
  }
  for (const v of VIEWS) {
    for (const pin of panels[v].pins.values()) {
      pin.el.classList.toggle('selected', pin.point.id === id && pin.point.view === view);
    }
  }
  drawGuide();
}

function step(delta) {
  if (!state || state.points.length === 0) return;
  let i = selected ? state.points.findIndex((p) => p.id === selected.id && p.view === selected.view) : -1;
  i = i < 0 ? (delta > 0 ? 0 : state.points.length - 1) : (i + delta + state.points.length) % state.points.length;
  select(state.points[i].id, state.points[i].view);
}

// The horizontal line on the other photo at the height the selected point must have there:
// both photos see the model's y the same way up to their own scale and offset.
function drawGuide() {
  for (const v of VIEWS) panels[v].guide.hidden = true;
  if (!state || !selected || !state.guide) return;
  const p = findPoint(selected.id, selected.view);
  if (!p || p.hidden) return;
  const other = selected.view === 'front' ? 'side' : 'front';
  const panel = panels[other];
  if (!state.views[other]) return;
  const [a, b] = selected.view === 'front' ? state.guide.front_to_side : state.guide.side_to_front;
  const pin = panels[selected.view].pins.get(`${p.id}/${p.view}`);
  const y = pin && pin.dragY != null ? pin.dragY : p.y;
  const v = a * y + b;
  panel.guide.style.top = `${v * panel.s + panel.ty}px`;
  panel.guide.querySelector('span').textContent = `height of ${p.id} (${state.guide.basis})`;
  panel.guide.dataset.y = String(v);
  panel.guide.hidden = false;
}

// --- edits ---------------------------------------------------------------------------
// Saves one point; `then` 'redetect' has the server re-detect around it in the same
// request (a drop with automatic re-detection on), which is then shown as its own undo step.
async function edit(id, view, before, after, record = 'new', then = null) {
  if (busy) return false;
  busy = true;
  const started = performance.now();
  say(then ? `saving ${id} (${view}) and re-detecting…` : `saving ${id} (${view})…`);
  const body = { id, view, observation: after };
  if (then) body.then = then;
  const r = await api(`/api/s/${subjectIndex}/point`, {
    method: 'POST',
    headers: { 'Content-Type': 'application/json', 'If-Match': `"${state.etag}"` },
    body: JSON.stringify(body),
  });
  busy = false;
  if (!r.ok) {
    say(r.body.error || `HTTP ${r.status}`, 'error');
    drawPins();
    return false;
  }
  const entry = { id, view, before, after };
  record_(entry, record);
  const what = after ? (after.hidden ? 'hidden' : after.source) : 'removed';
  const verb = { new: 'saved', undo: 'undone, back to', redo: 'redone, saved as' }[record];
  say(`${id} (${view}): ${verb} ${what}`, 'ok');
  if (r.body.redetect) showRedetected(r.body, 'keep', performance.now() - started);
  else if (r.body.redetect_error) say(`${id} (${view}): saved; ${r.body.redetect_error}`, 'error');
  apply(r.body);
  saveHistory();
  return true;
}

// A drop or a run of nudges: saved, and re-detected around when that is on.
function place(id, view, before, after) {
  return edit(id, view, before, after, 'new', autoRedetect() ? 'redetect' : null);
}

function record_(entry, record) {
  if (record === 'new') { undoStack.push(entry); redoStack = []; }
  else if (record === 'undo') redoStack.push(entry);
  else if (record === 'redo') undoStack.push(entry);
  if (undoStack.length > HISTORY_LIMIT) undoStack.splice(0, undoStack.length - HISTORY_LIMIT);
}

// The undo history lives in localStorage per landmark file, with the ETag of the version it
// leads to: a reload restores it only when the file is still that version (a change made
// elsewhere since would make its steps wrong).
function saveHistory() {
  if (!state) return;
  try {
    localStorage.setItem(HISTORY_KEY + state.file,
      JSON.stringify({ etag: state.etag, undo: undoStack, redo: redoStack }));
  } catch (e) { /* storage full or off: the history lasts this page only */ }
}

function loadHistory(s) {
  undoStack = [];
  redoStack = [];
  let saved = null;
  try { saved = JSON.parse(localStorage.getItem(HISTORY_KEY + s.file) || 'null'); } catch (e) { saved = null; }
  if (!saved) return '';
  if (saved.etag !== s.etag) return 'the file changed since this page last edited it: its undo history was dropped';
  undoStack = saved.undo || [];
  redoStack = saved.redo || [];
  return undoStack.length ? `undo history restored (${undoStack.length} step${undoStack.length > 1 ? 's' : ''})` : '';
}

// A batch (a re-detection, a turn of the side view) is undone and redone as one step.
async function sendBatch(entry, record) {
  if (busy) return false;
  busy = true;
  const back = record === 'undo';
  say(`${back ? 'undoing' : 'redoing'} ${entry.label}…`);
  const facingBefore = JSON.stringify(entry.facingBefore);
  const facingAfter = JSON.stringify(entry.facingAfter);
  const r = await api(`/api/s/${subjectIndex}/points`, {
    method: 'POST',
    headers: { 'Content-Type': 'application/json', 'If-Match': `"${state.etag}"` },
    body: JSON.stringify({
      points: entry.changes.map((c) => ({ id: c.id, view: c.view, observation: back ? c.before : c.after })),
      facing: facingBefore === facingAfter ? null : (back ? entry.facingBefore : entry.facingAfter),
    }),
  });
  busy = false;
  if (!r.ok) { say(r.body.error || `HTTP ${r.status}`, 'error'); return false; }
  record_(entry, record);
  say(`${entry.label}: ${back ? 'undone' : 'redone'} (${entry.changes.length} point${entry.changes.length === 1 ? '' : 's'})`, 'ok');
  highlight(entry.changes);
  apply(r.body);
  saveHistory();
  return true;
}

function undo() {
  const e = undoStack.pop();
  if (!e) { say('nothing to undo'); return; }
  const done = e.changes ? sendBatch(e, 'undo') : edit(e.id, e.view, e.after, e.before, 'undo');
  done.then((ok) => { if (!ok) undoStack.push(e); });
}

function redo() {
  const e = redoStack.pop();
  if (!e) { say('nothing to redo'); return; }
  const done = e.changes ? sendBatch(e, 'redo') : edit(e.id, e.view, e.before, e.after, 'redo');
  done.then((ok) => { if (!ok) redoStack.push(e); });
}

// --- re-detection --------------------------------------------------------------------
function autoRedetect() { return localStorage.getItem(AUTO_KEY) !== 'off'; }

// Asks the server to run the detector again with every manual point as a constraint
// (`turn` 'flip': after turning the side view round), and shows what moved.
async function redetect(turn) {
  if (busy || dragging || nudge) {
    // Asked while another edit is on its way: asked again once it has landed.
    clearTimeout(redetectTimer);
    redetectTimer = setTimeout(() => { redetectTimer = null; redetect(turn); }, REDETECT_DEBOUNCE_MS);
    return false;
  }
  clearTimeout(redetectTimer);
  busy = true;
  const started = performance.now();
  say(turn === 'flip' ? 'turning the side view round and re-detecting…' : 're-detecting…');
  const r = await api(`/api/s/${subjectIndex}/redetect`, {
    method: 'POST',
    headers: { 'Content-Type': 'application/json', 'If-Match': `"${state.etag}"` },
    body: JSON.stringify({ turn }),
  });
  busy = false;
  const ms = performance.now() - started;
  if (!r.ok) { say(r.body.error || `HTTP ${r.status}`, 'error'); return false; }
  showRedetected(r.body, turn, ms);
  apply(r.body);
  saveHistory();
  return true;
}

// Records a re-detection's moved points as one undo step, highlights them and says what
// moved; `ms` is how long the request took.
function showRedetected(body, turn, ms) {
  const d = body.redetect;
  const label = turn === 'flip' ? 'turn of the side view' : 're-detection';
  if (d.moved.length || turn === 'flip') {
    record_({ label, changes: d.moved, facingBefore: d.facing_before, facingAfter: d.facing_after }, 'new');
  }
  highlight(d.moved);
  document.body.dataset.redetectMs = String(Math.round(ms));
  document.body.dataset.redetectServerMs = String(Math.round(d.elapsed_ms));
  const w = d.warnings.length ? ` · ${d.warnings.join('; ')}` : '';
  const facing = turn === 'flip' ? ` · side now faces ${body.views.side.facing}` : '';
  say(`${label}: ${d.moved.length} point${d.moved.length === 1 ? '' : 's'} moved in ${Math.round(ms)} ms${facing}${w}`,
    d.warnings.length ? 'error' : 'ok');
}

function highlight(changes) {
  movedKeys = new Set(changes.map((c) => `${c.id}/${c.view}`));
  clearTimeout(movedTimer);
  movedTimer = setTimeout(() => {
    movedKeys = new Set();
    for (const el of document.querySelectorAll('.pin.moved')) el.classList.remove('moved');
  }, MOVED_HIGHLIGHT_MS);
}

function flipFacing() {
  if (!state || !state.views.side) { say('no side view to turn round'); return; }
  redetect('flip');
}

// --- nudging -------------------------------------------------------------------------
// Arrow keys move the selected point by whole photo pixels at once on screen; the moves
// are saved as one manual edit once the keys rest.
function nudgeSelected(dx, dy) {
  if (!selected || busy) return;
  const p = findPoint(selected.id, selected.view);
  if (!p || p.hidden) { say('select a seen point to nudge it'); return; }
  const panel = panels[p.view];
  const pin = panel.pins.get(`${p.id}/${p.view}`);
  if (!pin) return;
  if (!nudge || nudge.id !== p.id || nudge.view !== p.view) {
    if (nudge) flushNudge();
    nudge = { id: p.id, view: p.view, before: observationOf(p), timer: null };
  }
  pin.dragX = clamp((pin.dragX != null ? pin.dragX : p.x) + dx, 0, panel.width);
  pin.dragY = clamp((pin.dragY != null ? pin.dragY : p.y) + dy, 0, panel.height);
  layout(panel);
  clearTimeout(nudge.timer);
  nudge.timer = setTimeout(flushNudge, NUDGE_SAVE_MS);
}

function flushNudge() {
  const n = nudge;
  nudge = null;
  if (!n) return;
  clearTimeout(n.timer);
  const pin = panels[n.view].pins.get(`${n.id}/${n.view}`);
  if (!pin || pin.dragX == null) return;
  place(n.id, n.view, n.before, { x: round(pin.dragX), y: round(pin.dragY), source: 'manual' });
}

function toggleHidden() {
  if (!selected) { say('select a point first (j / k or click)'); return; }
  const p = findPoint(selected.id, selected.view);
  if (!p) return;
  if (!p.hidden) {
    edit(p.id, p.view, observationOf(p), { hidden: true, source: 'manual' });
    return;
  }
  // Bring a hidden point back where it was last seen, else mid-photo at the guide height.
  const seen = [...undoStack].reverse().find((e) => e.id === p.id && e.view === p.view && e.before && !e.before.hidden);
  const info = state.views[p.view];
  const at = seen ? { x: seen.before.x, y: seen.before.y } : { x: info.width / 2, y: info.height / 2 };
  edit(p.id, p.view, observationOf(p), { x: at.x, y: at.y, source: 'manual' });
}

async function setAccepted(accepted) {
  if (busy) return;
  busy = true;
  const r = await api(`/api/s/${subjectIndex}/verdict`, {
    method: 'POST',
    headers: { 'Content-Type': 'application/json', 'If-Match': `"${state.etag}"` },
    body: JSON.stringify({ accepted }),
  });
  busy = false;
  if (!r.ok) { say(r.body.error || `HTTP ${r.status}`, 'error'); return; }
  say(accepted ? `${r.body.subject} accepted` : `${r.body.subject} reopened`, 'ok');
  apply(r.body);
}

// --- the spoken clip -----------------------------------------------------------------
// The fitted face saying a short bundled clip, once per press. The server renders it on
// the first request after each fit (a second or two, giving way to refits) and then serves
// it at once. While the player is open, each new fit's clip replaces the last.
let speaking = false;
let speechPlays = 0; // makes every press a new load, so the clip starts again
// One clip request at a time: a fit that lands while one loads is spoken once it is in,
// so a run of quick edits costs the server one clip, not one per edit.
let clipLoading = false;
let clipPending = false;

function speak() {
  if (!state || !state.live.renders.length) { say('no fitted face to speak yet: wait for the fit'); return; }
  speaking = true;
  loadClip();
}

function loadClip() {
  if (clipLoading) { clipPending = true; return; }
  clipLoading = true;
  clipPending = false;
  const img = document.getElementById('speech-clip');
  speechPlays += 1;
  img.dataset.generation = String(state.live.generation);
  img.dataset.loaded = '';
  document.getElementById('speech-status').textContent = state.live.speech_cached ? '' : 'rendering…';
  img.src = url(`/api/s/${state.index}/speech.gif?g=${state.live.generation}&play=${speechPlays}`);
  img.hidden = false;
  drawSpeech();
}

function stopSpeaking() {
  speaking = false;
  clipPending = false;
  clipLoading = false; // an aborted load may never say so
  const img = document.getElementById('speech-clip');
  img.removeAttribute('src');
  img.hidden = true;
  document.getElementById('speech-status').textContent = '';
  drawSpeech();
}

function drawSpeech() {
  const button = document.getElementById('speak');
  button.disabled = !state || !state.live.renders.length;
  button.textContent = speaking ? '↻ Again' : '▶ Speak';
  document.getElementById('speech-stop').hidden = !speaking;
  document.getElementById('speech').dataset.state = speaking ? 'on' : 'off';
}

function setupSpeech() {
  const img = document.getElementById('speech-clip');
  const landed = () => {
    clipLoading = false;
    if (clipPending && speaking) loadClip();
  };
  img.addEventListener('load', () => {
    img.dataset.loaded = '1';
    document.getElementById('speech-status').textContent = '';
    landed();
  });
  // An image cannot show why it failed: ask again for the server's message.
  img.addEventListener('error', async () => {
    landed();
    if (!speaking || !img.getAttribute('src')) return;
    const r = await api(`/api/s/${state.index}/speech.gif`);
    document.getElementById('speech-status').textContent = 'no clip';
    say(r.body.error || `speech clip: HTTP ${r.status}`, 'error');
    // 409: no fitted face yet, or a refit was started for it: follow the fit.
    if (r.status === 409) poll();
  });
  document.getElementById('speak').addEventListener('click', speak);
  document.getElementById('speech-stop').addEventListener('click', stopSpeaking);
}

// --- state ---------------------------------------------------------------------------
function apply(s) {
  const newSubject = !state || state.index !== s.index;
  state = s;
  document.body.dataset.etag = s.etag;
  document.getElementById('subject').textContent = s.subject;
  document.getElementById('position').textContent = `subject ${s.index + 1} of ${s.count} · ${s.file}`;
  document.getElementById('accepted-badge').hidden = !s.accepted;
  // The detector was unsure which way the side photo faces: the operator checks it first.
  const doubt = document.getElementById('facing-doubt');
  const side = s.views.side;
  doubt.hidden = !(side && side.facing_doubtful);
  if (side && side.facing_doubtful) {
    doubt.textContent = `facing uncertain (${side.facing_confidence.toFixed(2)}): check which way the nose points`;
  }
  const acc = document.getElementById('accept');
  acc.classList.toggle('on', s.accepted);
  acc.textContent = s.accepted ? 'Accepted ✓' : 'Accept';
  document.getElementById('flip').disabled = !side;
  document.getElementById('facing').textContent = side
    ? `faces ${side.facing}${side.facing_source === 'manual' ? ' (set by hand)' : ''}` : '';
  document.getElementById('prev').disabled = s.index === 0;
  document.getElementById('next').disabled = s.index + 1 >= s.count;
  if (newSubject) {
    for (const v of VIEWS) {
      panels[v].fitted = false;
      if (s.views[v]) panels[v].img.src = url(`/api/s/${s.index}/photo/${v}`);
    }
    if (!selected && s.points.length) selected = { id: s.points[0].id, view: s.points[0].view };
  }
  if (selected && !findPoint(selected.id, selected.view)) selected = null;
  drawPins();
  drawList();
  drawGuide();
  drawLive();
}

function drawLive() {
  const live = state.live;
  const status = document.getElementById('fit-status');
  const section = document.querySelector('.result');
  section.classList.toggle('fitting', live.status === 'fitting');
  if (live.status === 'fitting') status.textContent = 'refitting…';
  else if (live.status === 'failed') status.textContent = `fit failed: ${live.error}`;
  else if (live.status === 'ready') {
    const w = live.warnings.length ? ` · ${live.warnings.length} warning(s): ${live.warnings.join('; ')}` : '';
    status.textContent = `fitted in ${Math.round(live.elapsed_ms)} ms${w}`;
  } else status.textContent = 'waiting for the first fit…';
  const box = document.getElementById('renders');
  if (live.generation !== shownGeneration && live.status !== 'fitting') {
    shownGeneration = live.generation;
    box.textContent = '';
    for (const name of live.renders) {
      const fig = document.createElement('figure');
      const img = document.createElement('img');
      img.alt = `${name} render`;
      img.dataset.name = name;
      img.src = url(`/api/s/${state.index}/render/${name}.png?g=${live.generation}`);
      const cap = document.createElement('figcaption');
      cap.textContent = name.replace('_', '-');
      fig.append(img, cap);
      box.appendChild(fig);
    }
    box.dataset.generation = String(live.generation);
    if (speaking && live.renders.length) loadClip();
  }
  drawSpeech();
  clearTimeout(pollTimer);
  if (live.status === 'fitting' || live.status === 'idle') pollTimer = setTimeout(poll, POLL_MS);
}

async function poll() {
  if (dragging || busy || nudge) { pollTimer = setTimeout(poll, POLL_MS); return; }
  const r = await api(`/api/s/${subjectIndex}/state`);
  if (r.ok && !dragging && !busy && !nudge) apply(r.body);
  else if (!r.ok) say(r.body.error || `HTTP ${r.status}`, 'error');
}

async function openSubject(index) {
  const r = await api(`/api/s/${index}/state`);
  if (!r.ok) { say(r.body.error || `HTTP ${r.status}`, 'error'); return; }
  subjectIndex = index;
  const q = new URLSearchParams(location.search);
  q.set('s', String(index));
  history.replaceState(null, '', `?${q}`);
  clearTimeout(redetectTimer);
  const restored = loadHistory(r.body);
  selected = null;
  shownGeneration = -1;
  state = null;
  stopSpeaking();
  say(restored);
  apply(r.body);
  drawQueue();
}

// The queue, in the server's order: the least confident reading first.
async function drawQueue() {
  const r = await api('/api/queue');
  const sel = document.getElementById('queue');
  if (!r.ok || !sel) return;
  sel.textContent = '';
  for (const q of r.body.subjects) {
    const o = document.createElement('option');
    o.value = String(q.index);
    o.textContent = q.error ? `${q.index + 1}. (unreadable)`
      : `${q.index + 1}. ${q.subject} · ${q.least_trust.toFixed(2)}${q.accepted ? ' ✓' : ''}`;
    sel.appendChild(o);
  }
  sel.value = String(subjectIndex);
}

// --- keys and buttons ----------------------------------------------------------------
document.addEventListener('keydown', (e) => {
  if (e.target.closest && e.target.closest('input, textarea, select')) return;
  const k = e.key;
  const mod = e.ctrlKey || e.metaKey;
  let handled = true;
  if (mod && (k === 'z' || k === 'Z')) { if (e.shiftKey) redo(); else undo(); }
  else if (mod && (k === 'y' || k === 'Y')) redo();
  else if (mod) handled = false;
  else if (k === 'j') step(1);
  else if (k === 'k') step(-1);
  else if (k.startsWith('Arrow')) {
    const d = e.shiftKey ? NUDGE_SHIFT_PX : NUDGE_PX;
    const [dx, dy] = { ArrowLeft: [-d, 0], ArrowRight: [d, 0], ArrowUp: [0, -d], ArrowDown: [0, d] }[k] || [0, 0];
    nudgeSelected(dx, dy);
  }
  else if (k === 'r') redetect('keep');
  else if (k === 'f') flipFacing();
  else if (k === 'h') toggleHidden();
  else if (k === 'z') undo();
  else if (k === 'y') redo();
  else if (k === 'a') setAccepted(!state.accepted);
  else if (k === 'n' || k === 'PageDown') { if (state.index + 1 < state.count) openSubject(state.index + 1); }
  else if (k === 'p' || k === 'PageUp') { if (state.index > 0) openSubject(state.index - 1); }
  else if (k === '0') { for (const v of VIEWS) fitPanel(panels[v]); }
  else if (k === 'l') { allLabels = !allLabels; for (const v of VIEWS) layout(panels[v]); }
  else if (k === 's') speak();
  else handled = false;
  if (handled) e.preventDefault();
});

window.addEventListener('resize', () => { for (const v of VIEWS) if (panels[v].width) fitPanel(panels[v]); });

document.addEventListener('DOMContentLoaded', () => {
  for (const v of VIEWS) setupPanel(v);
  setupSpeech();
  document.getElementById('prev').addEventListener('click', () => openSubject(state.index - 1));
  document.getElementById('next').addEventListener('click', () => openSubject(state.index + 1));
  document.getElementById('undo').addEventListener('click', undo);
  document.getElementById('redo').addEventListener('click', redo);
  document.getElementById('hide').addEventListener('click', toggleHidden);
  document.getElementById('accept').addEventListener('click', () => setAccepted(!state.accepted));
  document.getElementById('redetect').addEventListener('click', () => redetect('keep'));
  document.getElementById('flip').addEventListener('click', flipFacing);
  const auto = document.getElementById('auto-redetect');
  auto.checked = autoRedetect();
  auto.addEventListener('change', () => {
    localStorage.setItem(AUTO_KEY, auto.checked ? 'on' : 'off');
    if (!auto.checked) clearTimeout(redetectTimer);
  });
  document.getElementById('queue').addEventListener('change', (e) => openSubject(Number(e.target.value)));
  openSubject(subjectIndex);
});
