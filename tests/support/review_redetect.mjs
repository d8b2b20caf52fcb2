// Re-detection and the operator's tools of `facefit review` in Debian's headless Chromium,
// driven by playwright-core. Run by tests/review_browser.rs:
//
//   node review_redetect.mjs URL LANDMARKS.json DROP.json [timing]
//
// DROP.json names the point to drag and where it belongs ({"id", "view", "x", "y"}) and
// the view's reference points ({"reference": {id: [x, y]}}). The full run adds a point the
// file lacks, drags the named point to its place and lets the page re-detect, undoes and
// redoes the whole re-detection, reloads and undoes again from the remembered history,
// nudges a point with the arrow keys, flips the side's facing and undoes that, and turns
// the automatic re-detection off. `timing` only drags and measures. Prints one line per
// check, and `time:` lines with the measured answer times; exits 0 when all checks pass.
import { chromium } from 'playwright-core';
import { existsSync, mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';

const [url, landmarksPath, dropPath, mode] = process.argv.slice(2);
if (!url || !landmarksPath || !dropPath) {
  console.error('usage: node review_redetect.mjs URL LANDMARKS.json DROP.json [timing]');
  process.exit(2);
}
const drop = JSON.parse(readFileSync(dropPath, 'utf8'));
// Detection and fits take a second or two here; allow for a loaded machine.
const TIMEOUT_MS = 90000;
// The saved drop may differ from the aimed one by the mouse's whole screen pixels.
const DROP_TOLERANCE_PX = 2.0;
// How long the page is watched for a re-detection that must not come (a re-detection takes
// well under it).
const QUIET_MS = 1500;
const CHROMIUM_FLAGS = ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
  '--disable-background-networking', '--disable-component-update', '--disable-sync'];

let stage = 'start';
function at(name) { stage = name; }
function check(ok, what) {
  if (!ok) throw new Error(`FAILED: ${what}`);
  console.log(`ok: ${what}`);
}
const readFile = () => JSON.parse(readFileSync(landmarksPath, 'utf8'));
const obs = (file, id, view) => file.points[id] && file.points[id][view];
// Mean distance of a view's non-manual seen points to the reference.
function meanError(file, view) {
  const d = [];
  for (const [id, ref] of Object.entries(drop.reference)) {
    const o = obs(file, id, view);
    if (!o || o.hidden || o.source === 'manual') continue;
    d.push(Math.hypot(o.x - ref[0], o.y - ref[1]));
  }
  return d.length ? d.reduce((a, b) => a + b, 0) / d.length : NaN;
}
const sameObs = (a, b) => JSON.stringify(a) === JSON.stringify(b);
function samePoints(a, b) { return JSON.stringify(a.points) === JSON.stringify(b.points); }

async function etagChange(page, tag) {
  await page.waitForFunction((e) => document.body.dataset.etag !== e, tag);
}

// Screen position of an image point in a view's panel.
async function screenOf(page, view, x, y) {
  return page.evaluate(([v, px, py]) => {
    const p = panels[v];
    const r = p.viewport.getBoundingClientRect();
    return { x: r.left + px * p.s + p.tx, y: r.top + py * p.s + p.ty };
  }, [view, x, y]);
}

// What lies on top at the screen point: a pin as `id/view`, else the element's tag.
async function topAt(page, sx, sy) {
  return page.evaluate(([x, y]) => {
    const el = document.elementFromPoint(x, y);
    const pin = el && el.closest('.pin');
    return pin ? `${pin.dataset.id}/${pin.dataset.view}` : (el ? el.tagName + '.' + el.className : 'nothing');
  }, [sx, sy]);
}

// The first seen point of `view` other than `skip` whose pin is on top at its own place
// (neighbouring pins overlap where the detector put two points close together).
async function firstUncovered(page, view, skip) {
  const seen = await page.evaluate(([v, s]) => state.points
    .filter((p) => p.view === v && !p.hidden && p.id !== s)
    .map((p) => ({ id: p.id, x: p.x, y: p.y })), [view, skip]);
  for (const p of seen) {
    const a = await screenOf(page, view, p.x, p.y);
    if (await topAt(page, a.x, a.y) === `${p.id}/${view}`) return p;
  }
  throw new Error(`every ${view} pin is covered by another`);
}

async function dragTo(page, id, view, x, y) {
  const from = await page.evaluate(([i, v]) => {
    const q = state.points.find((p) => p.id === i && p.view === v);
    return { x: q.x, y: q.y };
  }, [id, view]);
  const a = await screenOf(page, view, from.x, from.y);
  const b = await screenOf(page, view, x, y);
  const under = await topAt(page, a.x, a.y);
  console.log(`drag: ${id} (${view}) from (${from.x.toFixed(1)}, ${from.y.toFixed(1)}) to (${x.toFixed(1)}, ${y.toFixed(1)})`);
  if (under !== `${id}/${view}`) {
    throw new Error(`the ${id} (${view}) pin at (${from.x.toFixed(1)}, ${from.y.toFixed(1)}) is covered by ${under}`);
  }
  await page.mouse.move(a.x, a.y);
  await page.mouse.down();
  await page.mouse.move((a.x + b.x) / 2, (a.y + b.y) / 2, { steps: 4 });
  await page.mouse.move(b.x, b.y, { steps: 4 });
  await page.mouse.up();
}

const profile = mkdtempSync(join(tmpdir(), 'facefit-redetect-chromium-'));
let context;
let page;
let code = 0;
try {
  context = await chromium.launchPersistentContext(profile, {
    executablePath: '/usr/bin/chromium', headless: true, args: CHROMIUM_FLAGS,
    viewport: { width: 1500, height: 980 }, deviceScaleFactor: 1,
  });
  page = context.pages()[0] || await context.newPage();
  page.setDefaultTimeout(TIMEOUT_MS);
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  at('open the page');
  await page.goto(url);
  await page.waitForSelector(`.pin[data-view="${drop.view}"]`);
  await page.waitForFunction(() => state.live.status === 'ready' || state.live.status === 'failed');
  check(await page.isChecked('#auto-redetect'), 'automatic re-detection after a drop is on by default');

  let added = null;
  if (mode !== 'timing') {
    at('add a missing point');
    const missing = await page.evaluate(() => state.missing[0]);
    check(missing && await page.isVisible(`#points li.missing[data-id="${missing.id}"][data-view="${missing.view}"]`),
      `the list offers the missing ${missing && missing.id} (${missing && missing.view}) after the others`);
    const order = await page.$$eval('#points li', (lis) => lis.map((li) => li.classList.contains('missing') ? 2 : (li.classList.contains('hidden') ? 1 : 0)));
    check(order.every((v, i) => i === 0 || order[i - 1] <= v), `seen points, then hidden, then missing (${order.join('')})`);
    const tag = await page.getAttribute('body', 'data-etag');
    await page.click(`#points li.missing[data-id="${missing.id}"][data-view="${missing.view}"] button.add`);
    await etagChange(page, tag);
    const o = obs(readFile(), missing.id, missing.view);
    check(o && o.source === 'manual' && Math.abs(o.x - missing.x) < 0.01 && Math.abs(o.y - missing.y) < 0.01
      && await page.locator(`.pin[data-id="${missing.id}"][data-view="${missing.view}"]`).count() === 1,
    `add places ${missing.id} as manual where the model puts it (${o && o.x}, ${o && o.y}), with a pin`);
    added = { id: missing.id, view: missing.view, x: o.x, y: o.y };
  }

  at('drag and re-detect');
  const before = readFile();
  const errorBefore = meanError(before, drop.view);
  const g0 = await page.evaluate(() => state.live.generation);
  const tag = await page.getAttribute('body', 'data-etag');
  const started = Date.now();
  await dragTo(page, drop.id, drop.view, drop.x, drop.y);
  const dropped = Date.now();
  await page.waitForFunction((e) => document.body.dataset.redetectMs && document.body.dataset.etag !== e, tag);
  const shown = Date.now();
  const highlighted = await page.locator('.pin.moved').count();
  await page.waitForFunction((g) => state.live.generation > g && state.live.status !== 'fitting'
    && [...document.querySelectorAll('#renders img')].every((i) => i.complete), g0);
  const refitted = Date.now();
  const serverMs = await page.evaluate(() => Number(document.body.dataset.redetectMs));
  const detectMs = await page.evaluate(() => Number(document.body.dataset.redetectServerMs));
  const fitMs = await page.evaluate(() => state.live.elapsed_ms);
  console.log(`time: drop to re-detected points shown ${shown - dropped} ms (the save and re-detect request ${serverMs} ms, `
    + `the re-detection in it ${detectMs} ms, `
    + `drag ${dropped - started} ms); drop to refitted renders shown ${refitted - dropped} ms (refit ${Math.round(fitMs)} ms)`);
  const detected = readFile();
  const placed = obs(detected, drop.id, drop.view);
  check(placed && placed.source === 'manual' && Math.hypot(placed.x - drop.x, placed.y - drop.y) < DROP_TOLERANCE_PX,
    `the dragged ${drop.id} stays manual at the drop (${placed && placed.x}, ${placed && placed.y})`);
  const moved = await page.evaluate(() => JSON.parse(localStorage.getItem(`facefit.review.history:${state.file}`)).undo.slice(-1)[0]);
  check(moved && moved.changes && moved.changes.length > 0 && moved.changes.every((c) => !(c.before && c.before.source === 'manual')),
    `the re-detection moved ${moved && moved.changes.length} points, none of them manual`);
  check(highlighted > 0, `the moved points are highlighted (${highlighted} pins)`);
  check(existsSync(`${landmarksPath}.bak`), 'the previous file is kept as .bak');
  const afterDrag = JSON.parse(readFileSync(`${landmarksPath}.bak`, 'utf8'));
  const errorAfter = meanError(detected, drop.view);
  if (mode === 'timing') throw 'done';
  console.log(`error: ${drop.view} points other than manual, mean ${errorBefore.toFixed(1)} px before, ${errorAfter.toFixed(1)} px after`);
  check(errorAfter < errorBefore, `the other ${drop.view} points moved closer to the reference (${errorBefore.toFixed(1)} -> ${errorAfter.toFixed(1)} px)`);

  at('undo the re-detection with z');
  let t = await page.getAttribute('body', 'data-etag');
  await page.keyboard.press('z');
  await etagChange(page, t);
  check(samePoints(readFile(), afterDrag), 'one z undoes the whole re-detection: the file has the points of before it');
  t = await page.getAttribute('body', 'data-etag');
  await page.keyboard.press('y');
  await etagChange(page, t);
  check(samePoints(readFile(), detected), 'y redoes it');

  at('reload and undo from the remembered history');
  await page.reload();
  await page.waitForSelector(`.pin[data-view="${drop.view}"]`);
  const restored = await page.textContent('#message');
  check(restored.includes('undo history restored'), `a reload restores the undo history ("${restored}")`);
  t = await page.getAttribute('body', 'data-etag');
  await page.keyboard.press('z');
  await etagChange(page, t);
  check(samePoints(readFile(), afterDrag), 'after the reload z still undoes the re-detection');
  t = await page.getAttribute('body', 'data-etag');
  await page.keyboard.press('y');
  await etagChange(page, t);
  check(samePoints(readFile(), detected), 'and y redoes it');

  at('nudge with the arrow keys');
  await page.click(`#points li[data-id="${added.id}"][data-view="${added.view}"]`);
  t = await page.getAttribute('body', 'data-etag');
  for (let i = 0; i < 3; i += 1) await page.keyboard.press('ArrowRight');
  await page.keyboard.press('Shift+ArrowDown');
  await etagChange(page, t);
  const nudged = obs(readFile(), added.id, added.view);
  check(nudged.source === 'manual' && Math.abs(nudged.x - (added.x + 3)) < 0.011 && Math.abs(nudged.y - (added.y + 10)) < 0.011,
    `three right arrows and a Shift+down move ${added.id} by (3, 10) photo px (${nudged.x}, ${nudged.y})`);
  await page.waitForFunction(() => !busy && !redetectTimer);

  at('flip the facing with f');
  const facing = readFile().views.side.facing;
  const beforeFlip = readFile();
  t = await page.getAttribute('body', 'data-etag');
  await page.keyboard.press('f');
  await page.waitForFunction((e) => document.body.dataset.etag !== e
    || document.getElementById('message').classList.contains('error'), t);
  const flipped = readFile();
  if (flipped.views.side.facing !== facing) {
    check(flipped.views.side.facing_source === 'manual', `f turns the side to ${flipped.views.side.facing}, set by hand`);
    t = await page.getAttribute('body', 'data-etag');
    await page.keyboard.press('z');
    await etagChange(page, t);
    const back = readFile();
    check(back.views.side.facing === facing && samePoints(back, beforeFlip), 'z turns it back with its points');
  } else {
    const said = await page.textContent('#message');
    check(said.includes('every point is kept') && samePoints(flipped, beforeFlip),
      `f on a profile with no face the other way round says so and keeps the points ("${said}")`);
  }

  at('turn automatic re-detection off');
  await page.uncheck('#auto-redetect');
  await page.reload();
  await page.waitForSelector(`.pin[data-view="${drop.view}"]`);
  check(!(await page.isChecked('#auto-redetect')), 'the toggle is remembered across a reload');
  t = await page.getAttribute('body', 'data-etag');
  const target = await firstUncovered(page, 'front', added.id);
  await dragTo(page, target.id, 'front', target.x + 6, target.y + 4);
  await etagChange(page, t);
  const one = await page.getAttribute('body', 'data-etag');
  await page.waitForTimeout(QUIET_MS);
  check(await page.getAttribute('body', 'data-etag') === one && !(await page.evaluate(() => document.body.dataset.redetectMs)),
    'with the toggle off a drop saves the point and nothing more');
  const dragged = obs(readFile(), target.id, 'front');
  await page.click('#redetect');
  await page.waitForFunction(() => document.body.dataset.redetectMs);
  check(dragged.source === 'manual' && sameObs(obs(readFile(), target.id, 'front'), dragged),
    `the Re-detect button re-detects, ${target.id} staying manual where it was dropped`);
  check(errors.length === 0, `no script errors (${errors.join('; ')})`);
} catch (e) {
  if (e !== 'done') {
    console.error(`during "${stage}": ${String(e && e.message ? e.message : e)}`);
    if (page) {
      const seen = await page.evaluate(() => JSON.stringify({
        live: typeof state !== 'undefined' && state ? state.live : null,
        message: document.getElementById('message').textContent,
      })).catch((err) => String(err));
      console.error(`page: ${seen}`);
    }
    code = 1;
  }
} finally {
  if (context) await context.close();
  rmSync(profile, { recursive: true, force: true });
}
process.exit(code);
