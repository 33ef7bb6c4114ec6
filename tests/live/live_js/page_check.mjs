// Browser check of the OpenMaster live page with Debian's Chromium (playwright-core, headless):
// opens the page served by the live server, waits for the stream, reads the joint angles the
// page shows (data attributes) at two moments, measures the rendered scene (pixel statistics of
// the WebGL canvas: variance, pixels of each console arm's colour), clicks "Engage right" and
// saves a screenshot. Prints a JSON summary on stdout.
//
//   node page_check.mjs http://127.0.0.1:PORT/ SCREENSHOT.png
import { chromium } from "playwright-core";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";

import { waitForJointChange } from "./page_wait.mjs";

const [url, shot] = process.argv.slice(2);
const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), "om-chromium-"));
const out = { errors: [] };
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
  page.on("pageerror", (e) => out.errors.push(`pageerror: ${e.message}`));
  page.on("console", (m) => {
    if (m.type() === "error") out.errors.push(`console: ${m.text()}`);
  });
  const external = [];
  page.on("request", (r) => {
    if (!r.url().startsWith(new URL(url).origin) && !r.url().startsWith("data:")) external.push(r.url());
  });
  await page.goto(url, { waitUntil: "load", timeout: 15000 });
  await page.waitForFunction(
    () => {
      const d = document.body.dataset;
      return Number(d.messages ?? 0) > 100 && d.leaderQRight && d.leaderQLeft && d.followerQRight &&
        Number(d.urdfJoints ?? 0) > 0 && d.stateRight;
    },
    null,
    { timeout: 20000 },
  );
  const read = () => page.evaluate(() => ({ ...document.body.dataset }));
  out.first = await read();
  // The page draws late on a loaded machine: wait for the shown joints to move.
  await waitForJointChange(page, out.first.leaderQRight, 2e-3);
  out.second = await read();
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
  await page.waitForTimeout(200);
  out.afterClick = await read();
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
