// Browser check of the live page's practice scene against a running
// `openmaster sim --scenario practice --ui` (playwright-core with Debian's Chromium, headless):
// waits until the page draws practice data (both instruments, the pieces, the sac's elements)
// and its endoscope view, then measures pixel statistics of the free view ("#scene canvas", the
// first canvas there) and of the endoscope view ("#endoscope canvas"): luminance variance
// (non-blank) and counts of pixels of the practice scene's colours (web/src/practice.js COLORS):
//   jaw    cyan   0x20d8e8  (the instruments' jaw blades)
//   tissue pink   0xe58fa5  (the sac; towards red 0xff2040 with tissue force)
//   piece  yellow 0xf0e020  (the cube pieces)
//   grip   magenta 0xe040ff (the grip-point markers)
// and checks the page's practice readouts (data attributes on <body>). Prints one JSON line
// ({"errors":[], "ok":true, "scene":{…}, "endoscope":{…}, "dataset":{…}, …}); exit 0 when ok.
//
//   node practice_check.mjs http://127.0.0.1:PORT/?token=… SCREENSHOT.png
import { chromium } from "playwright-core";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";

const [url, shot] = process.argv.slice(2);
const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), "om-chromium-"));
const out = { errors: [], steps: [] };
const t0 = Date.now();
const step = (s) => out.steps.push(`${((Date.now() - t0) / 1000).toFixed(1)}s ${s}`);
const fail = (s) => out.errors.push(s);

// Runs in the page: pixel statistics of one canvas (copied through a 2-D canvas; both WebGL
// canvases keep their drawing buffers).
function canvasStats(selector) {
  const src = document.querySelector(selector);
  if (!src) return null;
  const c = document.createElement("canvas");
  c.width = src.width;
  c.height = src.height;
  const g = c.getContext("2d");
  g.drawImage(src, 0, 0);
  const px = g.getImageData(0, 0, c.width, c.height).data;
  let sum = 0, sum2 = 0, n = 0;
  const count = { jaw: 0, tissue: 0, piece: 0, grip: 0, blue: 0, orange: 0 };
  for (let i = 0; i < px.length; i += 4) {
    const r = px[i], gr = px[i + 1], b = px[i + 2];
    const l = 0.299 * r + 0.587 * gr + 0.114 * b;
    sum += l;
    sum2 += l * l;
    n += 1;
    if (gr > r + 60 && b > r + 60 && Math.abs(gr - b) < 50) count.jaw += 1; // cyan jaws
    if (r > gr + 40 && r > b + 25 && b > gr + 4) count.tissue += 1; // pink → red sac
    if (r > 110 && gr > 0.8 * r && b < 0.5 * gr) count.piece += 1; // yellow pieces
    if (r > gr + 80 && b > gr + 80) count.grip += 1; // magenta grip markers
    if (b > r + 50 && b > gr + 10) count.blue += 1; // right console arm 0x4f8fd8 (as sim_check)
    if (r > b + 50 && r > gr + 10) count.orange += 1; // left console arm 0xd88f4f
  }
  const mean = sum / n;
  return { selector, width: c.width, height: c.height, mean, variance: sum2 / n - mean * mean, ...count };
}

let context;
try {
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
  page.on("pageerror", (e) => fail(`pageerror: ${e.message}`));
  page.on("console", (m) => {
    if (m.type() === "error") fail(`console: ${m.text()}`);
  });
  const external = [];
  page.on("request", (r) => {
    if (!r.url().startsWith(new URL(url).origin) && !r.url().startsWith("data:")) external.push(r.url());
  });
  await page.goto(url, { waitUntil: "load", timeout: 60000 });
  // Generous bounds: software WebGL on a loaded machine draws about one frame a second (seen:
  // one in five seconds beside a C++ build and two busy loops on two cores), the first frame
  // compiles every shader twice (free view and endoscope are two WebGL contexts), and the page
  // sets its practice readouts at ≤ 10 Hz of wall time when it draws.
  await page.waitForFunction(
    () => {
      const d = document.body.dataset;
      return d.practice === "1" && d.practiceInstruments === "2" && Number(d.practicePieces ?? 0) > 0 &&
        Number(d.practiceElements ?? 0) > 0 && d.endoscope === "1" && d.gripRight && d.gripLeft;
    },
    null,
    { timeout: 120000 },
  );
  step("practice data drawn");
  // A few more frames of both views, so that the pixels read hold every part of the scene
  // (the endoscope is aimed once both the board and the sac are known).
  const frames0 = await page.evaluate(() => Number(document.body.dataset.endoscopeFrames ?? 0));
  await page.waitForFunction(
    (f) => Number(document.body.dataset.endoscopeFrames ?? 0) >= f + 2,
    frames0,
    { timeout: 90000 },
  );
  step("frames");
  out.scene = await page.evaluate(canvasStats, "#scene canvas");
  out.endoscope = await page.evaluate(canvasStats, "#endoscope canvas");
  out.dataset = await page.evaluate(() => ({ ...document.body.dataset }));
  out.endoscopeVisible = await page.isVisible("#endoscope canvas");
  out.endoscopeLabel = await page.textContent("#endoscope .label");
  await page.screenshot({ path: shot });
  out.external = external;

  // Checks.
  const d = out.dataset;
  const s = out.scene;
  const e = out.endoscope;
  if (!s || s.variance < 30) fail(`free view blank (variance ${s?.variance})`);
  if (!e) fail("no #endoscope canvas");
  else {
    if (e.variance < 30) fail(`endoscope view blank (variance ${e.variance})`);
    if (e.jaw < 30) fail(`endoscope: too few jaw (cyan) pixels: ${e.jaw}`);
    if (e.tissue < 300) fail(`endoscope: too few tissue (pink) pixels: ${e.tissue}`);
    if (e.piece < 30) fail(`endoscope: too few piece (yellow) pixels: ${e.piece}`);
  }
  if (s && s.tissue < 5) fail(`free view: no tissue (pink) pixels: ${s.tissue}`);
  if (!out.endoscopeVisible) fail("endoscope canvas not visible");
  if (out.endoscopeLabel !== "endoscope") fail(`endoscope label: ${out.endoscopeLabel}`);
  for (const side of ["Right", "Left"]) {
    const g = (d[`grip${side}`] ?? "").split(",").map(Number);
    if (g.length !== 3 || !g.every(Number.isFinite)) fail(`grip${side}: ${d[`grip${side}`]}`);
    // The drawn wrist link (shaft end → yaw axis, from the message's grip point and jaw frame)
    // is the simulated instrument's 9 mm.
    const w = Number(d[`wristLinkMm${side}`]);
    if (!(Math.abs(w - 9) < 0.5)) fail(`wristLinkMm${side}: ${d[`wristLinkMm${side}`]}`);
  }
  // The FR3s stand at the bases the instrument messages give: the drawn flange lies on the
  // instrument's shaft line and the drawn tip (follower_state, F) at its shaft end (mm; the hands
  // stay still in a --ui session, so the newest messages of the channels agree).
  for (const side of ["Right", "Left"]) {
    for (const key of [`flangeLineMm${side}`, `tipShaftEndMm${side}`]) {
      if (!(Number(d[key]) < 5)) fail(`${key}: ${d[key]}`);
    }
  }
  const p0 = (d.piece0 ?? "").split(",").map(Number);
  if (p0.length !== 3 || !p0.every(Number.isFinite)) fail(`piece0: ${d.piece0}`);
  if (!Number.isFinite(Number(d.tissueForceMax))) fail(`tissueForceMax: ${d.tissueForceMax}`);
  if (external.length) fail(`external requests: ${external.join(" ")}`);
  out.ok = out.errors.length === 0;
} catch (e) {
  out.ok = false;
  fail(String(e.message ?? e));
} finally {
  if (context) await context.close();
  fs.rmSync(userDataDir, { recursive: true, force: true });
  out.seconds = (Date.now() - t0) / 1000;
}
process.stdout.write(JSON.stringify(out) + "\n");
process.exit(out.ok ? 0 : 1);
