// The browser test of `hexskin teach --web` (issue 24), in Debian's Chromium driven by
// playwright-core: open the page, touch a face for 300 ms, correct the answer with a joint slider
// and store the example, touch two faces at once (Shift) and accept, send bad messages, reload.
// Push times are exact because the page's clock is Playwright's fake clock (no waiting on the
// wall clock for a hold). Prints one JSON line of what it saw; exits 1 with the reason on failure.
//
//   node tests/web/teach_browser.mjs http://127.0.0.1:PORT/ [--screenshot FILE.png]
// The Rust test `cargo test -p tests --test teach_web` starts the server and runs this.
import { chromium } from 'playwright-core';

const args = process.argv.slice(2);
const url = args[0];
const shotAt = args.indexOf('--screenshot');
const screenshot = shotAt >= 0 ? args[shotAt + 1] : null;
if (!url) { console.error('usage: teach_browser.mjs URL [--screenshot FILE]'); process.exit(2); }

const FACE = 'r_shin/front';      // the first touch, corrected to a bent right knee
const JOINT = 'r_knee', BENT_RAD = 0.6;
const SECOND = 'l_thigh/front';   // pushed together with FACE in the second touch

const fail = (msg) => { throw new Error(msg); };
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

async function until(page, fn, what, arg) {
  for (let i = 0; i < 400; i++) {
    const v = await page.evaluate(fn, arg);
    if (v) return v;
    await sleep(25);
  }
  fail('timed out waiting for ' + what);
}

async function press(page, face, ms) {
  const p = await page.evaluate((f) => window.hexskin.faceAt(f), face);
  if (!p) fail(`face ${face} is not visible from the page's camera`);
  await page.mouse.move(p.x, p.y);
  await page.mouse.down();
  await page.clock.runFor(ms);
  await page.mouse.up();
}

// Let the answer's animation (requestAnimationFrame on the fake clock) play out.
async function settle(page) {
  for (let i = 0; i < 30; i++) { await page.clock.runFor(20); await sleep(5); }
}

const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
    '--disable-background-networking', '--disable-component-update', '--disable-sync'],
});
const seen = {};
try {
  const page = await (await browser.newContext({ viewport: { width: 1200, height: 760 } })).newPage();
  await page.clock.install({ time: new Date('2026-01-01T00:00:00Z') });
  page.on('pageerror', (e) => { seen.pageErrors = (seen.pageErrors || []).concat(String(e)); });
  await page.goto(url);
  await until(page, () => window.hexskin.ready, 'the first pose');
  // From here on the page's time moves only when the test says (clock.runFor).
  await page.clock.pauseAt(new Date('2026-01-01T00:01:00Z'));
  seen.session = await page.textContent('#session');

  // 1. One face, held 300 ms: the robot knows nothing yet.
  await press(page, FACE, 300);
  const g1 = await until(page, () => window.hexskin.guesses[0], 'the first guess');
  if (g1.push_ms[FACE] !== 300) fail('push time ' + JSON.stringify(g1.push_ms) + ', expected 300 ms');
  if (g1.considered !== 0) fail('a robot without examples considered ' + g1.considered);
  await settle(page);

  // 2. Correct: drag the knee to what was meant, store the example.
  await page.click('#correct');
  await page.evaluate(([j, v]) => {
    const s = document.querySelector(`#sliders input[data-joint="${j}"]`);
    s.value = v; s.dispatchEvent(new Event('input'));
  }, [JOINT, BENT_RAD]);
  await page.click('#store');
  const l1 = await until(page, () => window.hexskin.learned[0], 'the stored example');
  if (l1.examples !== 1) fail('examples after one correction: ' + l1.examples);
  await settle(page);

  // 3. Two faces in one touch (Shift held): the example's face is among them, so it answers.
  await page.keyboard.down('Shift');
  await press(page, FACE, 300);
  await press(page, SECOND, 150);
  await page.keyboard.up('Shift');
  const g2 = await until(page, () => window.hexskin.guesses[1], 'the second guess');
  if (g2.push_ms[FACE] !== 300 || g2.push_ms[SECOND] !== 150) fail('two-face touch ' + JSON.stringify(g2.push_ms));
  if (g2.considered !== 1) fail('the second touch considered ' + g2.considered + ' examples, expected 1');
  seen.second_knee_rad = g2.modification_rad[JOINT];
  if (!(seen.second_knee_rad > 0.3)) fail('the robot did not bend the knee: ' + seen.second_knee_rad);
  await settle(page);
  if (screenshot) await page.screenshot({ path: screenshot });

  // A second person at the same time: a session of their own, which knows the example but has
  // no touch of the first page's to accept.
  const other = await (await browser.newContext()).newPage();
  await other.goto(url);
  await until(other, () => window.hexskin.ready, 'the second page');
  seen.other_session = await other.textContent('#session');
  if (seen.other_session === seen.session) fail('two pages share session ' + seen.session);
  if (Number(await other.textContent('#examples')) !== 1) fail('the second session does not know the example');
  await other.evaluate(() => window.hexskin.send({ accept: {} }));
  const otherError = await until(other, () => window.hexskin.errors[0], 'the second page\'s accept');
  if (otherError !== 'no touch to accept') fail('second page accepted: ' + otherError);
  await other.close();

  await page.click('#accept');
  await until(page, () => window.hexskin.answers.some((a) => a.accepted), 'the accept');

  // 4. Bad messages: each is an error in the page, and nothing is stored.
  const bad = [
    '{"touch": ',
    { touch: { time_s: 0.5, push_ms: { 'nose/tip': 100 } } },
    { touch: { time_s: 0.5, push_ms: { [FACE]: -20 } } },
    '{"touch": {"time_s": 0.5, "push_ms": {"r_shin/front": NaN}}}',
  ];
  for (let i = 0; i < bad.length; i++) {
    await page.evaluate((m) => window.hexskin.send(m), bad[i]);
    await until(page, (n) => window.hexskin.errors.length >= n, 'error ' + (i + 1), i + 1);
  }
  seen.errors = await page.evaluate(() => window.hexskin.errors);
  seen.status_is_error = await page.evaluate(() => document.getElementById('status').className === 'error');
  if (!seen.status_is_error) fail('the page does not show the error');
  if (!seen.errors[1].includes('nose/tip')) fail('unknown face error: ' + seen.errors[1]);
  if (!seen.errors[2].includes('`r_shin/front` is -20 ms')) fail('negative push error: ' + seen.errors[2]);

  // 5. Reload: the same session continues, with what it learned.
  await page.reload();
  await until(page, () => window.hexskin.ready, 'the pose after the reload');
  seen.session_after_reload = await page.textContent('#session');
  seen.examples_after_reload = Number(await page.textContent('#examples'));
  seen.touches_after_reload = Number(await page.textContent('#touches'));
  if (seen.session_after_reload !== seen.session) fail('reload opened session ' + seen.session_after_reload);
  if (seen.examples_after_reload !== 1 || seen.touches_after_reload !== 2) fail('reload lost state: ' + JSON.stringify(seen));
  if (seen.pageErrors) fail('page errors: ' + seen.pageErrors.join('; '));
  seen.first_guess = g1;
  seen.second_guess = g2;
  console.log(JSON.stringify(seen));
} catch (e) {
  console.error('teach_browser: ' + e.message + ' ' + JSON.stringify(seen));
  process.exitCode = 1;
} finally {
  await browser.close();
}
