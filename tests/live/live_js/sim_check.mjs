// Browser check of the live page against a running `openmaster sim --ui` (playwright-core with
// Debian's Chromium, headless): waits for the stream, measures the rendered scene (pixel
// statistics of the WebGL canvas), reads the joint angles the page shows, clicks "Engage right"
// and waits until the page reports the right follower engaged, then switches to hands-on mode
// and drags the right handle with the mouse, waits for the follower to settle and reads the
// joints again. Prints a JSON summary on stdout (the drag the page sent, per axis, in m).
//
//   node sim_check.mjs http://127.0.0.1:PORT/ SCREENSHOT.png [DRAG_PX_X DRAG_PX_Y]
import { chromium } from "playwright-core";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";

import { waitForJointChange } from "./page_wait.mjs";

const [url, shot, dragX = "14", dragY = "-6"] = process.argv.slice(2);
const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), "om-chromium-"));
const out = { errors: [], steps: [] };
const step = (s) => out.steps.push(`${new Date().toISOString()} ${s}`);
let context;
try {
  context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
    headless: true,
    viewport: { width: 1200, height: 760 },
    args: [
      "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
      "--disable-component-update", "--disable-sync", "--no-first-run",
      "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
    ],
  });
  const page = context.pages()[0] ?? (await context.newPage());
  page.on("pageerror", (e) => out.errors.push(`pageerror: ${e.message}`));
  page.on("console", (m) => {
    if (m.type() === "error") out.errors.push(`console: ${m.text()}`);
  });
  const external = [];
  page.on("request", (r) => {
    if (!r.url().startsWith(new URL(url).origin) && !r.url().startsWith("data:")) external.push(r.url());
  });
  await page.goto(url, { waitUntil: "load", timeout: 60000 });
  await page.waitForFunction(
    () => {
      const d = document.body.dataset;
      return Number(d.messages ?? 0) > 200 && d.leaderQRight && d.followerQRight &&
        Number(d.urdfJoints ?? 0) > 0 && d.stateRight && d.handleScreenRight;
    },
    null,
    { timeout: 60000 },
  );
  step("stream");
  const read = () => page.evaluate(() => ({ ...document.body.dataset }));
  out.first = await read();
  out.scene = await page.evaluate(() => {
    const src = document.querySelector("#scene canvas");
    const c = document.createElement("canvas");
    c.width = src.width;
    c.height = src.height;
    const g = c.getContext("2d");
    g.drawImage(src, 0, 0);
    const px = g.getImageData(0, 0, c.width, c.height).data;
    let sum = 0, sum2 = 0, blue = 0, orange = 0, n = 0;
    for (let i = 0; i < px.length; i += 4) {
      const [r, gr, b] = [px[i], px[i + 1], px[i + 2]];
      const l = 0.299 * r + 0.587 * gr + 0.114 * b;
      sum += l;
      sum2 += l * l;
      n += 1;
      if (b > r + 50 && b > gr + 10) blue += 1; // right console arm 0x4f8fd8
      if (r > b + 50 && r > gr + 10) orange += 1; // left console arm 0xd88f4f
    }
    const mean = sum / n;
    return { width: c.width, height: c.height, mean, variance: sum2 / n - mean * mean, blue, orange };
  });
  await page.click('button[data-cmd="engage"][data-side="right"]');
  // Generous bounds: software WebGL under a loaded machine draws about one frame a second.
  await page.waitForFunction(() => document.body.dataset.stateRight === "engaged", null, { timeout: 60000 });
  step("engaged");
  out.engaged = await read();
  await page.check("#handson");
  await page.check('input[name=hside][value="right"]');
  await page.waitForTimeout(500);
  const [hx, hy] = (await read()).handleScreenRight.split(",").map(Number);
  out.handle = [hx, hy];
  await page.mouse.move(hx, hy);
  await page.mouse.down();
  const n = 12;
  for (let i = 1; i <= n; ++i) {
    await page.mouse.move(hx + (Number(dragX) * i) / n, hy + (Number(dragY) * i) / n);
    await page.waitForTimeout(30);
  }
  await page.mouse.up();
  step("dragged");
  // 3 s of the session's own time after the drag (the hand moves at ≤ 0.1 m/s, the follower
  // lags ≈ 0.23 s), however slowly a loaded machine runs the paced simulation.
  const streamTime = async () => Number((await read()).streamTimeS ?? 0);
  const dragEnd = await streamTime();
  out.dragEndStreamS = dragEnd;
  await page.waitForFunction(
    (t) => Number(document.body.dataset.streamTimeS ?? 0) >= t,
    dragEnd + 3.0,
    { timeout: 60000 },
  );
  out.settledStreamS = await streamTime();
  // The page draws late on a loaded machine: wait for the shown joints to move.
  await waitForJointChange(page, out.first.leaderQRight, 5e-3);
  out.second = await read();
  out.sent = (out.second.handsOnSentRight ?? "").split(",").map(Number);
  step("settled");
  await page.screenshot({ path: shot });
  out.external = external;
  out.ok = true;
} catch (e) {
  out.ok = false;
  out.errors.push(String(e.message ?? e));
} finally {
  if (context) await context.close();
  fs.rmSync(userDataDir, { recursive: true, force: true });
}
process.stdout.write(JSON.stringify(out) + "\n");
process.exit(out.ok ? 0 : 1);
