// End-to-end test of `facefit review` in Debian's headless Chromium, driven by
// playwright-core (which downloads no browser). Run by tests/review_browser.rs:
//
//   node review_e2e.mjs URL LANDMARKS.json [SCREENSHOT.png]
//
// Opens the page, drags a pin and checks the landmark file now holds that point at the new
// place as manual, marks a point hidden with the keyboard, undoes that, reloads and sees
// the saved state, checks the renders refresh after a change, and plays the spoken clip
// (s, the Speak button) and sees it follow the fit. Prints one line per
// check; exits 0 when all pass, 1 with the failing check's message otherwise.
import { chromium } from 'playwright-core';
import { mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';

const [url, landmarksPath, screenshot] = process.argv.slice(2);
if (!url || !landmarksPath) {
  console.error('usage: node review_e2e.mjs URL LANDMARKS.json [SCREENSHOT.png]');
  process.exit(2);
}
// Fits take under a second on the sample; allow for a loaded machine.
const TIMEOUT_MS = 60000;
// Longer than the spoken clip (2.5 s): the screenshot shows it at rest, not mid-word.
const CLIP_PLAYED_MS = 3000;
// Screen pixels the pin is dragged by.
const DRAG = { dx: 36, dy: 24 };
// The saved point may differ from the computed drop by rounding to 0.01 px and by the
// mouse's whole-pixel positions: half an image pixel is far below any real correction.
const TOLERANCE_PX = 0.75;

const CHROMIUM_FLAGS = ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
  '--disable-background-networking', '--disable-component-update', '--disable-sync'];

let stage = 'start';
// Names the stage a timeout happened in.
function at(name) { stage = name; }

function check(ok, what) {
  if (!ok) throw new Error(`FAILED: ${what}`);
  console.log(`ok: ${what}`);
}

// Whether the player shows a loaded clip, and what it shows (run in the page).
function clipShown() {
  const i = document.getElementById('speech-clip');
  return !i.hidden && i.dataset.loaded === '1' && i.complete && i.naturalWidth > 0;
}
function clipFacts() {
  const i = document.getElementById('speech-clip');
  return { w: i.naturalWidth, h: i.naturalHeight, src: i.getAttribute('src'), g: i.dataset.generation };
}

function observation(id, view) {
  const file = JSON.parse(readFileSync(landmarksPath, 'utf8'));
  return file.points[id] && file.points[id][view];
}

const profile = mkdtempSync(join(tmpdir(), 'facefit-review-chromium-'));
let context;
let page;
let code = 0;
try {
  context = await chromium.launchPersistentContext(profile, {
    executablePath: '/usr/bin/chromium',
    headless: true,
    args: CHROMIUM_FLAGS,
    viewport: { width: 1500, height: 980 },
    deviceScaleFactor: 1,
  });
  page = context.pages()[0] || await context.newPage();
  page.setDefaultTimeout(TIMEOUT_MS);
  const consoleErrors = [];
  page.on('pageerror', (e) => consoleErrors.push(String(e)));
  // The page-side helpers below, defined in every page the tab loads.
  await page.addInitScript({ content: `window.clipShown = ${clipShown}; window.clipFacts = ${clipFacts};` });
  at('open the page');
  await page.goto(url);
  await page.waitForSelector('.pin[data-view="front"]');
  await page.waitForFunction(() => Number(document.getElementById('renders').dataset.generation) >= 1
    && [...document.querySelectorAll('#renders img')].length === 4
    && [...document.querySelectorAll('#renders img')].every((i) => i.complete && i.naturalWidth > 0));
  check(true, 'the page shows pins and four renders');

  // The player: s plays the spoken clip of this fit, rendered on request, not by the fit.
  check(await page.evaluate(() => state.live.speech_cached === false), 'the fit rendered no speech clip');
  at('speak with s');
  await page.keyboard.press('s');
  await page.waitForFunction(clipShown);
  const clip = await page.evaluate(clipFacts);
  check(clip.src.includes('/speech.gif') && clip.w === 240 && clip.h === 300,
    `s plays the spoken clip of the fitted face (${clip.w} x ${clip.h})`);
  at('replay with the button');
  await page.click('#speak');
  await page.waitForFunction((before) => clipShown() && clipFacts().src !== before, clip.src);
  check(true, 'the Speak button replays the clip');
  // This script checks single edits: the re-detection a drop starts is review_redetect.mjs's.
  await page.uncheck('#auto-redetect');
  await page.waitForFunction(() => document.querySelectorAll('#queue option').length === state.count);
  const trusts = await page.$$eval('#queue option', (os) => os.map((o) => Number(o.textContent.split('·')[1])));
  check(trusts.every((t, i) => i === 0 || trusts[i - 1] <= t),
    `the queue menu lists the subjects least confident first (${trusts.join(', ')})`);

  // The first seen front point in the list: the least confident one.
  const target = await page.evaluate(() => {
    const p = state.points.find((q) => q.view === 'front' && !q.hidden);
    return { id: p.id, x: p.x, y: p.y, source: p.source, scale: panels.front.s };
  });
  const generationBefore = Number(await page.getAttribute('#renders', 'data-generation'));
  const pin = page.locator(`.pin[data-id="${target.id}"][data-view="front"]`);
  const box = await pin.boundingBox();
  const sx = Math.round(box.x + box.width / 2);
  const sy = Math.round(box.y + box.height / 2);
  const etag = await page.getAttribute('body', 'data-etag');
  await page.mouse.move(sx, sy);
  await page.mouse.down();
  await page.mouse.move(sx + DRAG.dx / 2, sy + DRAG.dy / 2, { steps: 4 });
  await page.mouse.move(sx + DRAG.dx, sy + DRAG.dy, { steps: 4 });
  await page.mouse.up();
  at('wait for the drag to be saved');
  await page.waitForFunction((e) => document.body.dataset.etag !== e, etag);
  const saved = observation(target.id, 'front');
  const expected = { x: target.x + DRAG.dx / target.scale, y: target.y + DRAG.dy / target.scale };
  check(saved && saved.source === 'manual', `dragged ${target.id} is saved as manual (${JSON.stringify(saved)})`);
  check(Math.abs(saved.x - expected.x) < TOLERANCE_PX && Math.abs(saved.y - expected.y) < TOLERANCE_PX,
    `dragged ${target.id} is saved at the drop (${saved.x.toFixed(2)}, ${saved.y.toFixed(2)}), expected (${expected.x.toFixed(2)}, ${expected.y.toFixed(2)})`);

  at('wait for the renders to refresh');
  await page.waitForFunction((g) => Number(document.getElementById('renders').dataset.generation) > g
    && [...document.querySelectorAll('#renders img')].every((i) => i.complete && i.naturalWidth > 0), generationBefore);
  const srcs = await page.$$eval('#renders img', (imgs) => imgs.map((i) => i.getAttribute('src')));
  check(srcs.every((s) => s.includes(`g=${generationBefore + 1}`) || Number(/g=(\d+)/.exec(s)[1]) > generationBefore),
    'the renders refreshed after the change');
  at('wait for the clip of the new fit');
  await page.waitForFunction(() => clipShown()
    && clipFacts().g === document.getElementById('renders').dataset.generation);
  check(true, 'the open player speaks the new fit after the change');

  // Mark another seen front point hidden with the keyboard, then undo.
  const second = await page.evaluate((skip) => {
    const p = state.points.find((q) => q.view === 'front' && !q.hidden && q.id !== skip);
    return { id: p.id, before: { x: p.x, y: p.y, source: p.source, confidence: p.confidence } };
  }, target.id);
  await page.click(`#points li[data-id="${second.id}"][data-view="front"]`);
  let tag = await page.getAttribute('body', 'data-etag');
  at('mark hidden with h');
  await page.keyboard.press('h');
  await page.waitForFunction((e) => document.body.dataset.etag !== e, tag);
  const hidden = observation(second.id, 'front');
  check(hidden && hidden.hidden === true && hidden.source === 'manual', `h marks ${second.id} hidden as manual`);
  check(await page.locator(`.pin[data-id="${second.id}"][data-view="front"]`).count() === 0,
    `the hidden ${second.id} has no pin`);

  tag = await page.getAttribute('body', 'data-etag');
  at('undo with z');
  await page.keyboard.press('z');
  await page.waitForFunction((e) => document.body.dataset.etag !== e, tag);
  const restored = observation(second.id, 'front');
  check(restored && !restored.hidden && restored.x === second.before.x && restored.y === second.before.y
    && restored.source === second.before.source, `z restores ${second.id} as it was (${JSON.stringify(restored)})`);

  // Reload: the page shows what the file holds.
  at('reload');
  await page.reload();
  await page.waitForSelector(`.pin[data-id="${second.id}"][data-view="front"]`);
  const after = await page.evaluate((id) => state.points.find((q) => q.id === id && q.view === 'front'), target.id);
  check(after.source === 'manual' && Math.abs(after.x - saved.x) < 1e-9 && Math.abs(after.y - saved.y) < 1e-9,
    `after a reload ${target.id} is manual at its saved place`);
  const li = await page.textContent(`#points li[data-id="${target.id}"][data-view="front"] .score`);
  check(li.includes('manual'), `the list shows ${target.id} as manual`);

  // A second tab with the same subject: once the first tab has saved, the second's edit
  // is refused with a message and the file keeps the first tab's change.
  at('open a second tab');
  const tab2 = await context.newPage();
  tab2.setDefaultTimeout(TIMEOUT_MS);
  tab2.on('pageerror', (e) => consoleErrors.push(String(e)));
  await tab2.goto(url);
  await tab2.waitForFunction(() => state && state.live.status === 'ready');
  await page.waitForFunction(() => state && state.live.status === 'ready');
  const first = await page.evaluate(() => ({ ...selected }));
  tag = await page.getAttribute('body', 'data-etag');
  at('hide in the first tab');
  await page.keyboard.press('h');
  await page.waitForFunction((e) => document.body.dataset.etag !== e, tag);
  const afterFirst = readFileSync(landmarksPath, 'utf8');
  at('edit in the stale second tab');
  await tab2.keyboard.press('h');
  await tab2.waitForFunction(() => document.getElementById('message').classList.contains('error'));
  const refusal = await tab2.textContent('#message');
  check(refusal.includes('another tab') && readFileSync(landmarksPath, 'utf8') === afterFirst,
    `a stale second tab's edit is refused with a message ("${refusal}")`);
  await tab2.close();
  tag = await page.getAttribute('body', 'data-etag');
  at('undo in the first tab');
  await page.keyboard.press('z');
  await page.waitForFunction((e) => document.body.dataset.etag !== e, tag);
  check(!observation(first.id, first.view).hidden, `z brings ${first.id} back in the first tab`);

  // Accept the subject, then step to the next subject in the queue and back.
  tag = await page.getAttribute('body', 'data-etag');
  at('accept with a');
  await page.keyboard.press('a');
  await page.waitForFunction((e) => document.body.dataset.etag !== e, tag);
  const accepted = JSON.parse(readFileSync(landmarksPath, 'utf8')).review;
  check(accepted && accepted.accepted === true && await page.isVisible('#accepted-badge'),
    'a accepts the subject and the file records it');
  const count = await page.evaluate(() => state.count);
  if (count > 1) {
    const subject = await page.evaluate(() => state.subject);
    at('next subject with n');
    await page.keyboard.press('n');
    await page.waitForFunction(() => state.index === 1 && document.querySelectorAll('.pin').length > 0);
    const other = await page.evaluate(() => state.subject);
    at('previous subject with p');
    await page.keyboard.press('p');
    await page.waitForFunction(() => state.index === 0);
    check(other !== subject && await page.evaluate(() => state.subject) === subject,
      `n and p step through the queue (${subject} -> ${other} -> ${subject})`);
  }

  check(consoleErrors.length === 0, `no script errors (${consoleErrors.join('; ')})`);

  // Zoom in on the front photo with the wheel, about the cursor, then pan by dragging the
  // background: the photo scales and moves, and the pins stay on their image points.
  at('zoom and pan');
  const front = await page.locator('#viewport-front').boundingBox();
  const zoom0 = await page.evaluate(() => ({ s: panels.front.s, tx: panels.front.tx, ty: panels.front.ty }));
  await page.mouse.move(front.x + front.width * 0.5, front.y + front.height * 0.36);
  for (let i = 0; i < 4; i += 1) await page.mouse.wheel(0, -120);
  await page.waitForFunction((s0) => panels.front.s > s0 * 1.5, zoom0.s);
  const zoom1 = await page.evaluate(() => ({ s: panels.front.s, tx: panels.front.tx, ty: panels.front.ty }));
  await page.mouse.move(front.x + 20, front.y + front.height - 20);
  await page.mouse.down();
  await page.mouse.move(front.x + 60, front.y + front.height - 50, { steps: 3 });
  await page.mouse.up();
  const zoom2 = await page.evaluate(() => ({ s: panels.front.s, tx: panels.front.tx, ty: panels.front.ty }));
  const pinAt = await page.evaluate(() => {
    const p = state.points.find((q) => q.view === 'front' && !q.hidden);
    const el = document.querySelector(`.pin[data-id="${p.id}"][data-view="front"]`);
    const expect = { x: p.x * panels.front.s + panels.front.tx, y: p.y * panels.front.s + panels.front.ty };
    return { x: parseFloat(el.style.left), y: parseFloat(el.style.top), expect };
  });
  check(zoom1.s > zoom0.s * 1.5 && Math.abs(zoom2.tx - zoom1.tx - 40) < 1 && Math.abs(zoom2.ty - zoom1.ty + 30) < 1
    && Math.abs(pinAt.x - pinAt.expect.x) < 0.01 && Math.abs(pinAt.y - pinAt.expect.y) < 0.01,
    `the wheel zooms (x${(zoom1.s / zoom0.s).toFixed(2)}) and a background drag pans (${(zoom2.tx - zoom1.tx).toFixed(1)}, ${(zoom2.ty - zoom1.ty).toFixed(1)}) with the pins on their points`);

  if (screenshot) {
    await page.waitForFunction(() => state.live.status === 'ready'
      && [...document.querySelectorAll('#renders img')].every((i) => i.complete && i.naturalWidth > 0)
      && document.querySelectorAll('#renders img').length === 4);
    // Zoom the front photo in on the eyes, where the names become readable, and select a
    // point so its height guide shows on the side photo.
    await page.keyboard.press('0');
    await page.mouse.move(front.x + front.width * 0.5, front.y + front.height * 0.36);
    for (let i = 0; i < 4; i += 1) await page.mouse.wheel(0, -120);
    await page.click('#points li:nth-child(3)');
    // The player open: the clip plays once and rests on the fitted face.
    await page.keyboard.press('s');
    await page.waitForFunction(clipShown);
    await page.waitForTimeout(CLIP_PLAYED_MS);
    await page.mouse.move(5, 5);
    await page.screenshot({ path: screenshot });
    console.log(`screenshot: ${screenshot}`);
  }
} catch (e) {
  console.error(`during "${stage}": ${String(e && e.message ? e.message : e)}`);
  if (page) {
    const seen = await page.evaluate(() => JSON.stringify({
      live: typeof state !== 'undefined' && state ? state.live : null,
      message: document.getElementById('message').textContent,
      renders: [...document.querySelectorAll('#renders img')].map((i) => [i.dataset.name, i.complete, i.naturalWidth]),
    })).catch((err) => String(err));
    console.error(`page: ${seen}`);
  }
  code = 1;
} finally {
  if (context) await context.close();
  rmSync(profile, { recursive: true, force: true });
}
process.exit(code);
