// Writes the soak report (report.json + report.txt) of a scripts/soak run directory from the
// session's summary.json, the `openmaster inspect` read-back and the RSS/recording-size samples.
//
//   node scripts/soak_report.mjs OUT_DIR SIM_EXIT WALL_S DURATION_S INJECT
import fs from "node:fs";
import path from "node:path";

const [dir, simExit, wallS, durationS, inject] = process.argv.slice(2);
const summary = JSON.parse(fs.readFileSync(path.join(dir, "session/summary.json"), "utf8"));
const inspect = fs.readFileSync(path.join(dir, "inspect.txt"), "utf8");
const samples = fs.readFileSync(path.join(dir, "samples.csv"), "utf8").trim().split("\n").slice(1)
  .map((l) => l.split(",").map(Number)).map(([t, rss, size]) => ({ t, rss_kb: rss, size }));

// --- Read-back (independent of the writer's counters): per-topic counts from `inspect`.
const topics = {};
let readBack = 0, complete = false;
for (const line of inspect.split("\n")) {
  const m = line.match(/^\s*\d+\s+(\/\S+)\s+\S+\s+(\d+)\s+[0-9a-f]{8}$/);
  if (m) topics[m[1]] = Number(m[2]);
  const t = line.match(/^messages (\d+)\s+chunks (\d+)\s+bad chunks (\d+)\s+complete (\w+)/);
  if (t) { readBack = Number(t[1]); complete = t[4] === "yes" && Number(t[3]) === 0; }
}
const rec = summary.recording;
const published = rec.messages + rec.dropped;  // every message a producer handed to the recorder
const masterRecorded = (topics["/openmaster/right/master_state"] ?? 0) + (topics["/openmaster/left/master_state"] ?? 0);
const lost = {
  published_to_recorder: published,
  written: rec.messages,
  dropped_in_lanes: rec.dropped,
  read_back: readBack,
  file_complete: complete,
  lost: published - readBack,
  master_states_published_on_link: summary.link.published,
  master_states_recorded: masterRecorded,
  master_states_lost: summary.link.published - masterRecorded,
};

// --- Memory over the session phase: while the recording was growing.
let lastGrow = 0;
for (let i = 1; i < samples.length; ++i) if (samples[i].size > samples[i - 1].size) lastGrow = i;
// The sample where the file reached its final size was taken after the writer closed it (the
// summary is written last), possibly while the analysis was already reading: it is not counted
// as session.
const session = samples.slice(0, lastGrow);
const analysisPhase = samples.slice(lastGrow);
const median = (xs) => { const s = [...xs].sort((a, b) => a - b); return s.length ? s[Math.floor(s.length / 2)] : NaN; };
const tenth = Math.max(1, Math.floor(session.length / 10));
// The first tenth starts after a warm-up (1 % of the session, at least 3 samples): the recorder's
// buffers, the model and the first chunk are allocated then.
const warm = Math.max(3, Math.floor(session.length / 100));
const first = session.slice(warm, warm + tenth).map((s) => s.rss_kb / 1024);
const last = session.slice(-tenth).map((s) => s.rss_kb / 1024);
const steady = session.slice(warm);
let slope = NaN;
if (steady.length > 2) {
  const n = steady.length, mx = steady.reduce((a, s) => a + s.t, 0) / n, my = steady.reduce((a, s) => a + s.rss_kb / 1024, 0) / n;
  let sxy = 0, sxx = 0;
  for (const s of steady) { sxy += (s.t - mx) * (s.rss_kb / 1024 - my); sxx += (s.t - mx) ** 2; }
  slope = sxx > 0 ? sxy / sxx : 0;  // MB per wall second
}
const rtf = summary.realtime_factor;
const memory = {
  samples: samples.length,
  session_samples: session.length,
  first_tenth_median_mb: median(first),
  last_tenth_median_mb: median(last),
  growth_mb: median(last) - median(first),
  growth_pct: (100 * (median(last) - median(first))) / median(first),
  slope_mb_per_sim_hour: (slope * 3600) / rtf,
  peak_session_mb: Math.max(...session.map((s) => s.rss_kb / 1024)),
  peak_analysis_mb: analysisPhase.length ? Math.max(...analysisPhase.map((s) => s.rss_kb / 1024)) : null,
};
const deadlines = {
  missed: summary.missed_deadlines,
  right: summary.right?.missed_deadlines,
  left: summary.left?.missed_deadlines,
};
const size = fs.statSync(path.join(dir, "session/session.mcap")).size;
const report = {
  command_exit: Number(simExit),
  simulated_s: summary.simulated_s,
  requested_s: Number(durationS),
  wall_s: Number(wallS),
  session_wall_s: summary.wall_s,
  realtime_factor: rtf,
  inject: inject || "none",
  link: summary.link,
  recording_bytes: size,
  recording_mb_per_sim_hour: size / 1e6 / (summary.simulated_s / 3600),
  disk: fs.readFileSync(path.join(dir, "df.txt"), "utf8").trim(),
  lost,
  memory,
  deadlines,
};
const flat = memory.growth_mb < 32 && memory.growth_pct < 5;
report.pass = {
  no_message_lost: lost.lost === 0 && lost.dropped_in_lanes === 0 && lost.file_complete && lost.master_states_lost === 0,
  memory_flat: flat,
  no_missed_deadline: deadlines.missed === 0,
  ran_full_duration: Math.abs(summary.simulated_s - Number(durationS)) < 1,
};
report.ok = Object.values(report.pass).every(Boolean);
fs.writeFileSync(path.join(dir, "report.json"), JSON.stringify(report, null, 2) + "\n");
const f = (x, d = 1) => (x === null || x === undefined || Number.isNaN(x) ? "-" : Number(x).toFixed(d));
const text = [
  `soak: ${f(summary.simulated_s, 0)} s simulated (procedure) in ${f(summary.wall_s)} s wall (${f(rtf)}x), faults: ${report.inject}`,
  `link        ${summary.link.published} master states published, ${summary.link.delivered} delivered`,
  `recording   ${lost.published_to_recorder} published to the recorder, ${lost.written} written, ${lost.dropped_in_lanes} dropped, ${lost.read_back} read back (complete: ${lost.file_complete ? "yes" : "no"}) -> lost ${lost.lost}`,
  `            master states recorded ${lost.master_states_recorded} of ${lost.master_states_published_on_link} published`,
  `            ${f(size / 1e9, 2)} GB (${f(report.recording_mb_per_sim_hour, 0)} MB per simulated hour); ${report.disk}`,
  `memory      RSS first tenth ${f(memory.first_tenth_median_mb)} MB, last tenth ${f(memory.last_tenth_median_mb)} MB (growth ${f(memory.growth_mb)} MB, ${f(memory.growth_pct, 2)} %), slope ${f(memory.slope_mb_per_sim_hour, 2)} MB per simulated hour, peak ${f(memory.peak_session_mb)} MB; analysis after the session peaks at ${f(memory.peak_analysis_mb)} MB`,
  `deadlines   ${deadlines.missed} missed (simulated time)`,
  `result      ${Object.entries(report.pass).map(([k, v]) => `${k}=${v ? "yes" : "NO"}`).join(" ")} -> ${report.ok ? "PASS" : "FAIL"}`,
].join("\n");
fs.writeFileSync(path.join(dir, "report.txt"), text + "\n");
console.log(text);
process.exit(report.ok && Number(simExit) === 0 ? 0 : 1);
