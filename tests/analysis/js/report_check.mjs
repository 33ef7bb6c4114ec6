// Render check of an OpenMaster report.html with Debian's Chromium (playwright-core, headless):
// opens the file offline, records page errors and any request that leaves the file, saves a
// full-page screenshot, and for every plot (svg.plot) rasterises it in the page and measures what
// was drawn: its on-screen size, the pixels that differ from the white background, the coloured
// ones among them (axes, grid and text are grey or black, data series are coloured) and the
// number of distinct colours. Prints one JSON line on stdout.
//
//   node report_check.mjs REPORT.html SCREENSHOT.png
import { chromium } from "playwright-core";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { pathToFileURL } from "node:url";

const [report, shot] = process.argv.slice(2);
if (!report || !shot) {
  console.error("usage: node report_check.mjs REPORT.html SCREENSHOT.png");
  process.exit(2);
}
const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), "om-report-chromium-"));
const out = { errors: [], external: [], plots: [] };
let context;
try {
  context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
    headless: true,
    viewport: { width: 1200, height: 900 },
    args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", "--no-first-run"],
  });
  const page = context.pages()[0] ?? (await context.newPage());
  page.on("pageerror", (e) => out.errors.push(`pageerror: ${e.message}`));
  page.on("console", (m) => {
    if (m.type() === "error") out.errors.push(`console: ${m.text()}`);
  });
  page.on("request", (r) => {
    const u = r.url();
    if (!u.startsWith("file:") && !u.startsWith("data:")) out.external.push(u);
  });
  await page.goto(pathToFileURL(path.resolve(report)).href, { waitUntil: "load", timeout: 20000 });
  await page.screenshot({ path: shot, fullPage: true });
  out.title = await page.title();
  out.plots = await page.evaluate(async () => {
    const results = [];
    for (const svg of document.querySelectorAll("svg.plot")) {
      const box = svg.getBoundingClientRect();
      const w = Math.max(1, Math.round(svg.width.baseVal.value));
      const h = Math.max(1, Math.round(svg.height.baseVal.value));
      const xml = new XMLSerializer().serializeToString(svg);
      const img = new Image();
      const loaded = new Promise((ok, fail) => {
        img.onload = ok;
        img.onerror = () => fail(new Error("svg did not rasterise"));
      });
      img.src = "data:image/svg+xml;charset=utf-8," + encodeURIComponent(xml);
      let drawn = 0, data = 0, colours = 0, error = "";
      try {
        await loaded;
        const c = document.createElement("canvas");
        c.width = w;
        c.height = h;
        const g = c.getContext("2d");
        g.fillStyle = "#ffffff";
        g.fillRect(0, 0, w, h);
        g.drawImage(img, 0, 0, w, h);
        const px = g.getImageData(0, 0, w, h).data;
        const seen = new Set();
        for (let i = 0; i < px.length; i += 4) {
          const r = px[i], gg = px[i + 1], b = px[i + 2];
          if (r > 245 && gg > 245 && b > 245) continue;  // background
          ++drawn;
          // Axes, grid and labels are grey or black; the data series are drawn in colour.
          if (Math.max(r, gg, b) - Math.min(r, gg, b) > 48) ++data;
          seen.add(((r >> 4) << 8) | ((gg >> 4) << 4) | (b >> 4));
        }
        colours = seen.size;
      } catch (e) {
        error = e.message;
      }
      const fig = svg.closest("figure");
      results.push({
        title: (fig?.querySelector("figcaption")?.textContent ?? svg.getAttribute("aria-label") ?? "").trim(),
        width: Math.round(box.width), height: Math.round(box.height),
        declared_drawn: Number(svg.getAttribute("data-drawn") ?? -1),
        drawn_pixels: drawn, data_pixels: data, colours, error,
      });
    }
    return results;
  });
} catch (e) {
  out.errors.push(`check: ${e.message}`);
} finally {
  if (context) await context.close();
  fs.rmSync(userDataDir, { recursive: true, force: true });
}
out.ok = out.errors.length === 0 && out.external.length === 0 && out.plots.length > 0;
console.log(JSON.stringify(out));
process.exit(out.ok ? 0 : 1);
