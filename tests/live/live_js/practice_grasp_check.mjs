// Status: not run by CTest yet. It passed 6 of 6 runs on a lightly loaded machine (66-87 s) and
// failed 6 of 6 beside two busy loops: the page takes every channel (≈ 5000 messages/s) and falls
// 30-170 s behind the stream there. The page must subscribe only to what it draws (and drop stale
// frames) before this can be a suite test.
//
// Browser check of a hands-on grasp in the live page's practice scene, against a running
// `openmaster sim --scenario practice --ui … --config practice_grasp.yaml` (playwright-core with
// Debian's Chromium, headless). The page is driven the way a person drives it:
//   - Scale 1 typed into #scale and "Set right" clicked (while the right hand is released), so a
//     hand motion moves the instrument tip as far; "Engage right" clicked;
//   - "drive a hand" (#handson) ticked, side right; the right handle (the green sphere) grabbed
//     with the mouse and held down for the whole run: left drag moves it in the view plane,
//     shift+drag in depth;
//   - the instrument's grip point is brought over piece 0, then down to 6 mm above the piece's
//     centre (the scripted operator's grasp height), watching the page's readouts (dataset
//     gripRight and piece0, frame S, mm) between moves; the grasp key G is then pressed and held
//     (the page closes the grasp gradually, to 1); 1.2 s of session time later the handle is
//     dragged up 25 mm. The page must have shown piece 0 in the right jaws (dataset heldRight)
//     between the closing and the lift, and the piece must rise with the jaws.
// The check passes when, after the lift, heldRight is "0" and piece 0's centre is at least
// MIN_LIFT_MM above where it rested, and still so a second of session time later.
//
// How drags become grip-point motion (nothing of it is read from the page's code):
//   - pixels → hand displacement in W (the page's world frame): learnt at the start from three
//     small drags (x, y, shift+y) and what the page reports it sent (dataset handsOnSentRight);
//   - hand → tip: the adapter's scale (1, set above) and alignment; the simulated follower sets
//     each arm's alignment to its base's rotation in S (src/sim/follower_platform.cpp, whatever
//     follower.<side>.alignment_F_W says), so that the tip moves in S as the hand moves in W:
//     Δp_S = s·Δp_W (the right arm's F is rotated +π/2 about z in S, and A = R_FS undoes it).
//   - the loop is closed on the grip point the page shows, so errors of this model (and the
//     wrist's motion, which carries the grip point around the shaft end) are corrected.
// The jaws point down at the grasp because practice_grasp.yaml offsets the instrument-wrist map
// (with the console wrist's posture there, the jaws point down); see that file.
//
// Timing: the page shows the session late: it takes every channel (≈ 5000 messages/s) and, with
// software WebGL on a shared 2-core machine, was seen 0-13 s behind beside a C++ build and
// 30-170 s behind (the lag growing) beside two `nice` busy loops. So a wait for "the session has
// done what was asked" is a wait on the page's stream time (dataset streamTimeS) reaching the
// session time at which the command was sent plus the motion's duration. The session time of
// "now" comes from a view-only Foxglove WebSocket connection of this script (no token, one 50-Hz
// channel): a clock only; it sends nothing. Every wait is bounded (BUDGET_MS for the run): a page
// that falls too far behind fails the check with its lag in the message. The page's readouts
// drive four waits (engaged, over the piece, at the grasp height, lifted), one more per
// correction; each call into the page also waits behind the stream on the page's main thread.
// Environment: OM_DEBUG=1 prints each motion and move on stderr.
//
// Prints one JSON line ({"errors":[…],"ok":bool,"lift_mm":…,"steps":[…],"seconds":…,…});
// exit 0 when ok.
//
//   node practice_grasp_check.mjs http://127.0.0.1:PORT/?token=… [SCREENSHOT.png]
import { chromium } from "playwright-core";
import wsProtocol from "@foxglove/ws-protocol";
import WebSocket from "ws";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";

const { FoxgloveClient } = wsProtocol;

const [url, shot] = process.argv.slice(2);
const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), "om-chromium-"));
const out = { errors: [], ok: false, steps: [] };
const t0 = Date.now();
// Each step with the page's lag behind the session then (s), once the clock runs.
let lagNow = () => "";
const step = (s) => out.steps.push(`${((Date.now() - t0) / 1000).toFixed(1)}s ${s}${lagNow()}`);
const fail = (s) => out.errors.push(s);
const debug = process.env.OM_DEBUG ? (...a) => console.error(((Date.now() - t0) / 1000).toFixed(1), ...a) : () => {};

// The task, S frame, mm.
const GRIP_ABOVE_MM = 6; // grip point above the piece's centre when closing (as the scripted grasp)
const HOVER_MM = 10; // above that before descending (the jaw tips 2 mm over the piece's top)
const LIFT_MM = 25; // the lift asked for
const MIN_LIFT_MM = 10; // the lift required
const HOVER_TOL_MM = 8; // the descent starts with a horizontal correction
const GRASP_TOL_MM = 1.5; // as the scripted operator's settle_m
const CLOSE_S = 1.2; // s of session time from the grasp at 1 to the lift
const SCALE = 1; // typed into #scale
// Hand limits of the session (session/page_control.hpp HandsOnLimits): 0.1 m/s.
const HAND_SPEED_M_S = 0.1;
// After a hand motion: the follower's response (≈ 230 ms lag) and settling, s of session time.
const SETTLE_S = 1.0;
// Whole run: within the test's budget even on a loaded machine.
const BUDGET_MS = 180000;
const left = () => Math.max(1000, BUDGET_MS - (Date.now() - t0));
// A call into a page that far behind can outlast its wait's bound: the run ends here at the latest.
const watchdog = setTimeout(() => {
  out.ok = false;
  fail(`time budget exceeded (${(BUDGET_MS + 15000) / 1000} s)${lagNow()}`);
  out.seconds = Number(((Date.now() - t0) / 1000).toFixed(1));
  process.stdout.write(JSON.stringify(out) + "\n");
  try { fs.rmSync(userDataDir, { recursive: true, force: true }); } catch {}
  process.exit(1);
}, BUDGET_MS + 15000);

const sub = (a, b) => a.map((v, i) => v - b[i]);
const add = (a, b) => a.map((v, i) => v + b[i]);
const norm = (a) => Math.hypot(...a);
const vec = (s) => (s ?? "").split(",").map(Number);
const fmt = (a, d = 2) => a.map((v) => v.toFixed(d)).join(",");
// S ← W for the right arm (see above), and back.
const sFromW = (w) => w.map((v) => v * SCALE);
const wFromS = (s) => s.map((v) => v / SCALE);

// The session clock: the newest log time on one channel, s.
function sessionClock(pageUrl) {
  const u = new URL(pageUrl);
  const protocol = "foxglove.websocket.v1";
  FoxgloveClient.SUPPORTED_SUBPROTOCOL = protocol;
  const client = new FoxgloveClient({ ws: new WebSocket(`ws://${u.host}/`, [protocol]) });
  const clock = { now: 0, error: null, close: () => { try { client.close(); } catch {} } };
  client.on("error", (e) => (clock.error = String(e?.message ?? e)));
  client.on("advertise", (list) => {
    for (const ch of list) if (ch.topic === "/openmaster/scene/objects") client.subscribe(ch.id);
  });
  client.on("message", ({ timestamp }) => {
    const t = Number(timestamp) * 1e-9;
    if (t > clock.now) clock.now = t;
  });
  return clock;
}

let context;
let clock;
try {
  clock = sessionClock(url);
  context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
    headless: true,
    viewport: { width: 1200, height: 760 },
    args: [
      "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
      "--disable-component-update", "--disable-sync", "--no-first-run",
      // WebGL on the CPU (no GPU on test machines).
      "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
    ],
  });
  const page = context.pages()[0] ?? (await context.newPage());
  // Clicks and key presses wait for the page's main thread, which the stream keeps busy.
  page.setDefaultTimeout(90000);
  page.on("pageerror", (e) => fail(`pageerror: ${e.message}`));
  page.on("console", (m) => {
    if (m.type() === "error") fail(`console: ${m.text()}`);
  });
  const read = async () => {
    const ds = await page.evaluate(() => ({ ...document.body.dataset }));
    lastStream = Number(ds.streamTimeS ?? 0);
    return ds;
  };
  const until = (fn, arg, ms = 60000) => page.waitForFunction(fn, arg, { timeout: Math.min(ms, left()) });
  // The waits below run in the page and answer once (each call into the page waits behind the
  // stream's messages on the page's main thread, a fraction of a second on a loaded machine).
  // Once the page has drawn data of session time ≥ t (s), and `more` frames after that: the
  // dataset.
  const pageAt = async (t, more = 1, ms = 90000) => {
    const ds = await page.evaluate(
      ([x, k, tmo]) =>
        new Promise((resolve) => {
          const end = performance.now() + tmo;
          let at = -1;
          const tick = () => {
            const d = document.body.dataset;
            if (at < 0 && Number(d.streamTimeS ?? 0) >= x) at = Number(d.frames ?? 0);
            if (at >= 0 && Number(d.frames ?? 0) >= at + k) return resolve({ ...d });
            if (performance.now() > end) return resolve(null);
            requestAnimationFrame(tick);
          };
          tick();
        }),
      [t, more, Math.min(ms, left())],
    );
    if (!ds) throw new Error(`the page did not show session time ${t.toFixed(2)} s in time${lagNow()}`);
    lastStream = Number(ds.streamTimeS ?? 0);
    return ds;
  };
  // Once the page has sent hands-on displacement other than `before` (its readout): the new one.
  const sentChange = (before, ms = 20000) =>
    page.evaluate(
      ([b, tmo]) =>
        new Promise((resolve) => {
          const end = performance.now() + tmo;
          const tick = () => {
            const s = document.body.dataset.handsOnSentRight ?? "0,0,0";
            if (s !== b) return resolve(s);
            if (performance.now() > end) return resolve(null);
            requestAnimationFrame(tick);
          };
          tick();
        }),
      [before, Math.min(ms, left())],
    );
  let lastStream = 0;
  lagNow = () => (clock.now > 0 && lastStream > 0 ? ` [page ${(clock.now - lastStream).toFixed(1)} s behind]` : "");

  await page.goto(url, { waitUntil: "load", timeout: 60000 });
  await until(
    () => {
      const d = document.body.dataset;
      return d.practice === "1" && d.commands === "1" && d.gripRight && d.piece0 && d.heldRight &&
        d.handleScreenRight && d.stateRight && Number(d.streamTimeS ?? 0) > 0;
    },
    null,
    120000,
  );
  step("practice data drawn");
  let d = await read();
  const rest = vec(d.piece0); // S, mm
  const grip0 = vec(d.gripRight);
  out.rest_mm = rest;
  out.grip_start_mm = grip0;
  if (d.heldRight !== "-1") fail(`heldRight at the start: ${d.heldRight}`);

  // Scale 1 (the hand is released at the start of a --ui session), then engage.
  await page.fill("#scale", String(SCALE));
  await page.click("#scale-right");
  await until((v) => {
    try {
      const c = JSON.parse(document.body.dataset.lastControl ?? "{}");
      return c.cmd === "scale" && c.side === "right" && c.value === v;
    } catch { return false; }
  }, SCALE, 10000);
  await page.click('button[data-cmd="engage"][data-side="right"]');
  await until(() => document.body.dataset.stateRight === "engaged", null, 90000);
  step("engaged");
  // The instrument's wrist takes the console wrist's posture at engagement (rate limited): where
  // the grip point is a second of session time after the page showed the engagement.
  const gripEngaged = vec((await pageAt(Number((await read()).streamTimeS) + 1.0, 1, 30000)).gripRight);
  out.grip_engaged_mm = gripEngaged;
  await page.check("#handson");
  await page.check('input[name=hside][value="right"]');
  // The page sends hands-on messages from now on (the pedal latched by Engage): what it has sent.
  let sentNow = (await pageAt(0, 2)).handsOnSentRight ?? "0,0,0";

  // Grab the handle (retried once should the press miss it: the first drag then sends nothing).
  let cursor;
  const grab = async () => {
    const [hx, hy] = vec((await read()).handleScreenRight);
    cursor = [hx, hy];
    await page.mouse.move(hx, hy);
    await page.mouse.down();
  };
  // One mouse motion (px) with or without shift; waits until the page has sent what it made of it
  // (a frame), returns that hand displacement (W, m).
  const motion = async (px, py, shift) => {
    if (shift) await page.keyboard.down("Shift");
    cursor = [cursor[0] + px, cursor[1] + py];
    await page.mouse.move(cursor[0], cursor[1]);
    if (shift) await page.keyboard.up("Shift");
    const now = await sentChange(sentNow);
    if (now === null) return [0, 0, 0]; // nothing sent: the press missed the handle
    const moved = sub(vec(now), vec(sentNow));
    sentNow = now;
    debug("motion", px.toFixed(2), py.toFixed(2), shift ? "shift" : "", "sent mm", fmt(moved.map((v) => v * 1000)), "clock", clock.now.toFixed(2));
    return moved;
  };

  // Learn the mapping pixels → W from three small drags.
  const CAL_PX = 4;
  await grab();
  let ex = await motion(CAL_PX, 0, false);
  if (norm(ex) < 1e-6) {
    await page.mouse.up();
    await pageAt(0, 2);
    await grab();
    ex = await motion(CAL_PX, 0, false);
  }
  const ey = await motion(0, CAL_PX, false);
  const es = await motion(0, CAL_PX, true);
  // Columns: W per pixel of x drag, y drag, shift+y drag.
  const M = [ex, ey, es].map((c) => c.map((v) => v / CAL_PX));
  out.w_per_px_mm = M.map((c) => fmt(c.map((v) => v * 1000), 4));
  const det3 = (a, b, c) =>
    a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0]);
  const det = det3(M[0], M[1], M[2]);
  if (!(Math.abs(det) > 1e-12)) throw new Error(`drags did not move the hand (W per px ${out.w_per_px_mm.join(" | ")})`);
  // Pixels (x, y, shift-y) for a W displacement (Cramer's rule).
  const pixelsFor = (w) => [
    det3(w, M[1], M[2]) / det,
    det3(M[0], w, M[2]) / det,
    det3(M[0], M[1], w) / det,
  ];
  step("drag mapping learnt");

  // A hand displacement (W, m) as drags: chunks of at most `chunkM`, each a view-plane motion then
  // a depth motion (a frame apart: the page reads shift from each pointer event). Returns the
  // session time when the last of it was sent.
  const drag = async (w, chunkM = 0.02) => {
    const n = Math.max(1, Math.ceil(norm(w) / chunkM));
    for (let k = 0; k < n; ++k) {
      const [px, py, ps] = pixelsFor(w.map((v) => v / n));
      if (Math.hypot(px, py) > 0.01) await motion(px, py, false);
      if (Math.abs(ps) > 0.01) await motion(0, ps, true);
    }
    return clock.now;
  };
  // Waits until the page shows the session settled after a motion sent at session time t.
  const settle = (t, w) => pageAt(t + norm(w) / HAND_SPEED_M_S + SETTLE_S);
  // Moves the grip point to goalOf() (S, mm) from `grip` (where it is, or is predicted to be):
  // one motion, then up to `tries` − 1 corrections on what the page then shows, until within
  // `tol`. lateralFirst: each motion as a horizontal one, then a vertical one (for the descent
  // between the open jaws: the jaws go down only once over the piece).
  const moveGrip = async (name, goalOf, tol, tries, grip, chunkM, lateralFirst) => {
    let e = sub(goalOf(), grip);
    for (let k = 0; k < tries && !(k > 0 && norm(e) <= tol); ++k) {
      debug(name, k, "grip", fmt(grip), "goal", fmt(goalOf()), "err", norm(e).toFixed(2));
      const w = wFromS(e).map((v) => v / 1000);
      let t;
      if (lateralFirst) {
        await drag([w[0], w[1], 0], chunkM);
        t = await drag([0, 0, w[2]], chunkM);
      } else {
        t = await drag(w, chunkM);
      }
      d = await settle(t, w);
      const before = grip;
      grip = vec(d.gripRight);
      // How far the grip point went for the hand motion (≈ the scale, the wrist's share aside).
      if (k === 0) out[`${name}_motion_ratio`] = Number((norm(sub(grip, before)) / norm(e)).toFixed(3));
      pieceNow = vec(d.piece0);
      e = sub(goalOf(), grip);
    }
    debug(name, "done", "grip", fmt(grip), "goal", fmt(goalOf()), "err", norm(e).toFixed(2));
    return { grip, err: norm(e) };
  };
  // Waits until the session clock reaches t (s).
  const sessionAt = async (t, ms = 30000) => {
    const end = Date.now() + Math.min(ms, left());
    while (clock.now < t) {
      if (Date.now() > end) throw new Error(`session clock stuck at ${clock.now.toFixed(3)} s (waiting for ${t.toFixed(3)} s)`);
      await new Promise((r) => setTimeout(r, 20));
    }
  };

  // Over piece 0, then down to the grasp height (the piece's x, y as shown; its resting height).
  let pieceNow = rest;
  const hoverGoal = () => [pieceNow[0], pieceNow[1], rest[2] + GRIP_ABOVE_MM + HOVER_MM];
  const graspGoal = () => [pieceNow[0], pieceNow[1], rest[2] + GRIP_ABOVE_MM];
  // The first motion: the grip point as it was once engaged, moved by what the drags so far sent.
  const predicted = add(gripEngaged, sFromW(vec(sentNow).map((v) => v * 1000)));
  const hover = await moveGrip("hover", hoverGoal, HOVER_TOL_MM, 3, predicted, 0.035, false);
  out.hover_error_mm = Number(hover.err.toFixed(2));
  if (hover.err > HOVER_TOL_MM) throw new Error(`grip point not over piece 0: ${hover.err.toFixed(2)} mm off (${fmt(hover.grip)})`);
  step(`over piece 0 (${hover.err.toFixed(2)} mm off the hover point)`);
  const down = await moveGrip("grasp", graspGoal, GRASP_TOL_MM, 3, hover.grip, 0.005, true);
  out.grasp_error_mm = Number(down.err.toFixed(2));
  out.grip_at_close_mm = down.grip;
  out.piece_at_close_mm = pieceNow;
  if (down.err > GRASP_TOL_MM) throw new Error(`grip point not at the grasp height: ${down.err.toFixed(2)} mm off (${fmt(down.grip)})`);
  step(`at the grasp height (${down.err.toFixed(2)} mm off)`);

  // Close: hold G until the page's grasp reaches 1; a moment later (session time) lift: the
  // handle up by LIFT_MM (W's z is S's z), G still held.
  await page.keyboard.down("KeyG");
  await until(() => {
    try { return JSON.parse(document.body.dataset.lastHand ?? "{}").grasp >= 1; } catch { return false; }
  }, null, 60000);
  const closedAt = clock.now;
  step("grasp key held: the page's grasp at 1");
  await sessionAt(closedAt + CLOSE_S);
  const liftW = [0, 0, LIFT_MM / 1000 / SCALE];
  const tl = await drag(liftW, 0.013);
  step("lift dragged");
  // What the page showed between closing and lifting: the piece in the jaws.
  d = await pageAt(closedAt + CLOSE_S - 0.1);
  out.held_before_lift = d.heldRight;
  out.jaw_held = d.jawRight;
  out.pinch_n = Number(d.pinchRight);
  if (d.heldRight !== "0") fail(`piece 0 not in the right jaws after closing (heldRight ${d.heldRight}, jaws ${d.jawRight}, pinch ${d.pinchRight} N)`);
  step(`closed: heldRight ${d.heldRight} (jaws ${d.jawRight}, pinch ${d.pinchRight} N)`);
  d = await settle(tl, liftW);
  const settledAt = Number(d.streamTimeS);
  const lifted = vec(d.piece0);
  out.lift_mm = Number((lifted[2] - rest[2]).toFixed(2));
  out.piece_lifted_mm = lifted;
  out.grip_lifted_mm = vec(d.gripRight);
  out.held_after_lift = d.heldRight;
  step(`lifted: piece 0 z ${lifted[2].toFixed(1)} mm (${out.lift_mm} mm up), heldRight ${d.heldRight}`);
  // A second of session time later: still in the jaws, still up.
  d = await pageAt(settledAt + 1.0);
  const later = vec(d.piece0);
  out.lift_later_mm = Number((later[2] - rest[2]).toFixed(2));
  out.held_later = d.heldRight;
  if (out.held_after_lift !== "0" || out.held_later !== "0") fail(`piece 0 not held after the lift (heldRight ${out.held_after_lift}, then ${out.held_later})`);
  if (!(out.lift_mm >= MIN_LIFT_MM && out.lift_later_mm >= MIN_LIFT_MM)) {
    fail(`piece 0 lifted ${out.lift_mm} mm, then ${out.lift_later_mm} mm (at least ${MIN_LIFT_MM} mm wanted)`);
  }
  await page.keyboard.up("KeyG");
  await page.mouse.up();
  out.page_lag_s = Number((clock.now - Number(d.streamTimeS)).toFixed(2));
  out.frames = Number(d.frames);
  if (shot) await page.screenshot({ path: shot });
  out.ok = out.errors.length === 0;
} catch (e) {
  out.ok = false;
  fail(String(e.message ?? e));
} finally {
  if (clock?.error) fail(`session clock: ${clock.error}`);
  clock?.close();
  if (context) await context.close();
  fs.rmSync(userDataDir, { recursive: true, force: true });
  out.seconds = Number(((Date.now() - t0) / 1000).toFixed(1));
}
clearTimeout(watchdog);
process.stdout.write(JSON.stringify(out) + "\n");
process.exit(out.ok ? 0 : 1);
