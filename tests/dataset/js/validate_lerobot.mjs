#!/usr/bin/env node
// validate_lerobot.mjs: independent validator of a LeRobot v2.1 / v3.0 dataset directory (used by
// the C++ tests on what `openmaster export --lerobot` writes). It trusts nothing the writer says:
// every value is read back from the Parquet files with hyparquet (+ hyparquet-compressors), and
// lengths, indices, timestamps and statistics are recomputed from the data.
//
// Usage: node validate_lerobot.mjs DIR [--dump-episode E] [--tolerance-rel R] [--max-errors-per-check N]
//   --dump-episode E          also output every column of episode E ("episode" key)
//   --tolerance-rel R         relative tolerance of stats means (default 1e-6; std gets 10x, see below)
//   --max-errors-per-check N  keep at most N messages per kind of error and place (default 20;
//                             0 = no limit); "error_count" always counts all of them
//
// Output: ONE JSON object on stdout:
//   {"ok", "layout": "v2.1"|"v3.0"|null, "episodes", "frames", "features": {name: {dtype, shape}},
//    "errors": [...], "error_count", "warnings": [...],
//    "checked": {"episodes", "stats_values", "rows"},
//    "episode"?: {"index", "file", "columns": {name: [value per row]}}}
//   episodes = episode records in the metadata; frames = rows read from all data files.
//   Dumped values: floats are the exact doubles of the stored values (float32 -> its double),
//   int64 as numbers (strings beyond 2^53), lists as arrays, NaN/Infinity/-Infinity/-0 as strings.
// Exit status: 0 ok, 1 errors found, 2 usage.
//
// Checks (all errors are collected; nothing stops at the first):
//  info.json  required keys per layout; codebase_version; totals are non-negative integers;
//             fps > 0; chunks_size > 0; splits.train == "0:<total_episodes>"; v2.1 total_chunks ==
//             ceil(total_episodes / chunks_size) and total_videos (if present) == episodes x video
//             features; every feature {dtype, shape, names} (dtype known, shape non-empty positive
//             integers, names null / flat string array of length prod(shape) / object of such
//             arrays (video/image: length prod(shape) or len(shape)), no duplicate names); the
//             default columns timestamp float32 [1], frame_index/episode_index/index/task_index int64 [1].
//  tasks      v2.1 meta/tasks.jsonl, v3.0 meta/tasks.parquet (task_index INT64, task string, and
//             the "pandas" key/value metadata naming "task" as the index column, which is what
//             makes pandas.read_parquet / LeRobot's load_tasks index the frame by task string);
//             indices 0..total_tasks-1 unique; task strings unique; count == total_tasks.
//  episodes   v2.1 meta/episodes.jsonl + meta/episodes_stats.jsonl; v3.0 meta/episodes/chunk-*/file-*.parquet
//             (column types, meta/episodes/{chunk,file}_index == the file holding the row);
//             indices 0..N-1 in order; N == total_episodes; length > 0; tasks known.
//  data       v2.1 one file per episode from data_path (episode_chunk = episode_index // chunks_size);
//             v3.0 the file from data/chunk_index + data/file_index, rows [dataset_from_index,
//             dataset_to_index) of all data files concatenated in path order (LeRobot's order),
//             which must lie inside that file; every non-video/image feature is a column and no
//             other column exists; physical type matches dtype; no nulls; list features hold
//             prod(shape) elements per row; per episode: rows == length, episode_index == E,
//             frame_index == 0..length-1, index == dataset offset + frame (contiguous over the
//             dataset in episode order), |timestamp - frame_index/fps| <= 1e-4 s and strictly
//             increasing, task_index == index of the episode's first task; every data file on disk
//             is referenced; sum(length) == total_frames == rows in all data files.
//  stats      per episode and numeric feature (incl. the default scalar columns), per dimension,
//             recomputed in float64: min/max exactly equal (the stored number, or the stored
//             number rounded to float32 for float32 features); mean within max(R*|x|, 1e-9);
//             std (population, ddof=0) within 10*max(R*|x|, 1e-9), or |std_a^2 - std_b^2| <= R^2 *
//             (mean^2 + std^2) (the cancellation error of the one-pass E[x^2]-mean^2 formula when
//             std << |mean|); count == [length]. meta/stats.json (if present; a warning if absent
//             in v3.0) the same over all frames. Extra stats (quantiles q01..q99) are not checked.

import fs from 'node:fs'
import path from 'node:path'
import { parquetMetadata, parquetReadObjects } from 'hyparquet'
import { compressors } from 'hyparquet-compressors'
import { toArrayBuffer, toJsonSafe } from './lib/common.mjs'

const DTYPES = new Set(['float32', 'float64', 'int64', 'int32', 'bool', 'string', 'video', 'image'])
const PHYS = { float32: 'FLOAT', float64: 'DOUBLE', int64: 'INT64', int32: 'INT32', bool: 'BOOLEAN', string: 'BYTE_ARRAY' }
const NUMERIC = new Set(['float32', 'float64', 'int64', 'int32', 'bool'])
const DEFAULT_FEATURES = { timestamp: 'float32', frame_index: 'int64', episode_index: 'int64', index: 'int64', task_index: 'int64' }
const STAT_KEYS = ['min', 'max', 'mean', 'std', 'count']
const REQUIRED_INFO = {
  'v2.1': ['codebase_version', 'robot_type', 'total_episodes', 'total_frames', 'total_tasks', 'total_chunks',
    'chunks_size', 'fps', 'splits', 'data_path', 'features'],
  'v3.0': ['codebase_version', 'robot_type', 'total_episodes', 'total_frames', 'total_tasks', 'chunks_size',
    'fps', 'splits', 'data_path', 'features', 'data_files_size_in_mb'],
}
const TS_TOL = 1e-4 // LeRobot's check_timestamps_sync tolerance_s

// ---------------------------------------------------------------------------------- arguments
function usage(msg) {
  process.stderr.write(`validate_lerobot: ${msg}\nusage: validate_lerobot.mjs DIR [--dump-episode E] [--tolerance-rel R] [--max-errors-per-check N]\n`)
  process.exit(2)
}
function parseArgs(argv) {
  const a = { tolRel: 1e-6, dump: null, maxPer: 20 }
  const rest = []
  for (let i = 0; i < argv.length; i++) {
    const k = argv[i]
    const next = () => { if (i + 1 >= argv.length) usage(`missing value for ${k}`); return argv[++i] }
    if (k === '--dump-episode') { const v = Number(next()); if (!Number.isInteger(v) || v < 0) usage('--dump-episode needs an integer >= 0'); a.dump = v }
    else if (k === '--tolerance-rel') { const v = Number(next()); if (!(v >= 0) || !Number.isFinite(v)) usage('--tolerance-rel needs a number >= 0'); a.tolRel = v }
    else if (k === '--max-errors-per-check') { const v = Number(next()); if (!Number.isInteger(v) || v < 0) usage('--max-errors-per-check needs an integer >= 0'); a.maxPer = v }
    else if (k === '-h' || k === '--help') usage('help')
    else if (k.startsWith('--')) usage(`unknown option ${k}`)
    else rest.push(k)
  }
  if (rest.length !== 1) usage('exactly one DIR expected')
  a.dir = rest[0]
  return a
}

// ------------------------------------------------------------------------------ error collector
class Collector {
  constructor(maxPer) { this.maxPer = maxPer; this.errors = []; this.count = 0; this.perKind = new Map(); this.warnings = [] }
  /** kind groups similar messages (same check, file, feature) for the per-kind cap. */
  err(kind, msg) {
    this.count++
    const n = (this.perKind.get(kind) ?? 0) + 1
    this.perKind.set(kind, n)
    if (this.maxPer === 0 || n <= this.maxPer) this.errors.push(msg)
  }
  warn(msg) { if (!this.warnings.includes(msg)) this.warnings.push(msg) }
  finish() {
    if (this.maxPer === 0) return
    for (const [kind, n] of this.perKind) if (n > this.maxPer) this.errors.push(`${kind}: ${n - this.maxPer} more errors of this kind not shown (${n} in all)`)
  }
}

// ----------------------------------------------------------------------------------- utilities
const fmt = (v) => typeof v === 'number' ? (Number.isNaN(v) ? 'NaN' : String(v)) : typeof v === 'bigint' ? v.toString() : JSON.stringify(v)
const isInt = (v) => Number.isInteger(v)
const isNonNegInt = (v) => Number.isInteger(v) && v >= 0
const prod = (shape) => shape.reduce((p, x) => p * x, 1)
const pad = (n, w) => String(n).padStart(w, '0')

/** Python str.format subset used by LeRobot path templates: {name}, {name:03d}, {name:d}. */
function formatTemplate(tpl, vars) {
  let bad = null
  const s = tpl.replace(/\{([A-Za-z_][A-Za-z0-9_]*)(?::([^}]*))?\}/g, (_, name, spec) => {
    if (!(name in vars)) { bad = `unknown placeholder {${name}}`; return '' }
    const v = vars[name]
    if (spec === undefined || spec === '' || spec === 's') return String(v)
    const m = /^(0?)(\d*)d$/.exec(spec)
    if (!m) { bad = `unsupported format spec {${name}:${spec}}`; return '' }
    return m[1] ? pad(v, Number(m[2] || 0)) : String(v).padStart(Number(m[2] || 0), ' ')
  })
  return { path: s, error: bad }
}

/** JSON.parse that also accepts Python's bare NaN / Infinity / -Infinity tokens. */
function parseJsonLenient(text) {
  try { return JSON.parse(text) } catch (e0) {
    let out = '', i = 0, inStr = false
    while (i < text.length) {
      const c = text[i]
      if (inStr) { out += c; if (c === '\\') { out += text[i + 1] ?? ''; i += 2; continue } if (c === '"') inStr = false; i++; continue }
      if (c === '"') { inStr = true; out += c; i++; continue }
      if (text.startsWith('NaN', i)) { out += '"\\u0000NaN"'; i += 3; continue }
      if (text.startsWith('-Infinity', i)) { out += '"\\u0000-Infinity"'; i += 9; continue }
      if (text.startsWith('Infinity', i)) { out += '"\\u0000Infinity"'; i += 8; continue }
      out += c; i++
    }
    const map = { '\u0000NaN': NaN, '\u0000Infinity': Infinity, '\u0000-Infinity': -Infinity }
    try { return JSON.parse(out, (k, v) => (typeof v === 'string' && v in map) ? map[v] : v) } catch { throw e0 }
  }
}

/** Flatten nested arrays into out; returns false when a non-array appears where depth says array. */
function flatten(v, depth, out) {
  if (depth === 0) { out.push(v); return true }
  if (!Array.isArray(v) && !ArrayBuffer.isView(v)) return false
  for (const x of v) if (!flatten(x, depth - 1, out)) return false
  return true
}
/** Recursively flatten any nesting of arrays (for stats values). */
const deepFlat = (v) => Array.isArray(v) ? v.flatMap(deepFlat) : ArrayBuffer.isView(v) ? Array.from(v) : [v]

/** Stored stats number -> JS number (bigint, bool, NaN strings). undefined when not a number. */
function statNum(v) {
  if (typeof v === 'number') return v
  if (typeof v === 'bigint') return Number(v)
  if (typeof v === 'boolean') return v ? 1 : 0
  if (v === 'NaN') return NaN
  if (v === 'Infinity') return Infinity
  if (v === '-Infinity') return -Infinity
  return undefined
}

/** Files below dir (relative to root) whose name ends in .parquet, sorted by path string. */
function listParquet(root, rel) {
  const out = []
  const walk = (r) => {
    let ents
    try { ents = fs.readdirSync(path.join(root, r), { withFileTypes: true }) } catch { return }
    for (const e of ents) {
      const p = r ? `${r}/${e.name}` : e.name
      if (e.isDirectory()) walk(p)
      else if (e.name.endsWith('.parquet')) out.push(p)
    }
  }
  walk(rel)
  return out.sort()
}

// --------------------------------------------------------------------------------- parquet I/O
/** Top-level columns of a Parquet schema: name -> {leafType, listDepth, leaves, logical, converted}. */
function schemaColumns(md) {
  const s = md.schema
  const cols = new Map()
  const walk = (k, rep) => {
    const e = s[k]
    const n = e.num_children ?? 0
    const r = rep + (e.repetition_type === 'REPEATED' ? 1 : 0)
    if (!n) return { next: k + 1, leaves: [{ el: e, rep: r }] }
    let j = k + 1
    const leaves = []
    for (let c = 0; c < n; c++) { const w = walk(j, r); leaves.push(...w.leaves); j = w.next }
    return { next: j, leaves }
  }
  let k = 1
  for (let c = 0; c < (s[0].num_children ?? 0); c++) {
    const e = s[k]
    const w = walk(k, 0)
    const leaf = w.leaves.length === 1 ? w.leaves[0] : null
    cols.set(e.name, {
      leafType: leaf ? leaf.el.type : 'GROUP',
      listDepth: leaf ? leaf.rep : null,
      leaves: w.leaves.length,
      logical: leaf?.el.logical_type?.type,
      converted: leaf?.el.converted_type,
      optional: e.repetition_type === 'OPTIONAL',
    })
    k = w.next
  }
  return cols
}

function makeReader(root, C) {
  const cache = new Map()
  return async function read(rel, where = rel) {
    if (cache.has(rel)) return cache.get(rel)
    let res = null
    const abs = path.join(root, rel)
    try {
      const bytes = new Uint8Array(fs.readFileSync(abs))
      const ab = toArrayBuffer(bytes)
      const md = parquetMetadata(ab)
      const rows = await parquetReadObjects({ file: ab, compressors })
      if (rows.length !== Number(md.num_rows)) C.err(`read ${rel}`, `${rel}: read ${rows.length} rows, footer num_rows ${md.num_rows}`)
      const kv = Object.fromEntries((md.key_value_metadata ?? []).map(x => [x.key, x.value ?? null]))
      res = { rel, md, rows, cols: schemaColumns(md), kv }
    } catch (e) {
      C.err(`read ${rel}`, fs.existsSync(abs) ? `${where}: cannot read Parquet file ${rel}: ${e && e.message ? e.message : e}` : `${where}: file ${rel} does not exist`)
    }
    cache.set(rel, res)
    return res
  }
}

// -------------------------------------------------------------------------------------- stats
/** Per-dimension float64 statistics of a row-major matrix (n rows x d). Two-pass mean/std. */
function computeStats(vals, n, d) {
  const st = { n, min: new Float64Array(d), max: new Float64Array(d), mean: new Float64Array(d), m2: new Float64Array(d) }
  for (let j = 0; j < d; j++) {
    let mn = Infinity, mx = -Infinity, s = 0, nan = false
    for (let i = 0; i < n; i++) {
      const v = vals[i * d + j]
      if (Number.isNaN(v)) nan = true
      if (v < mn) mn = v
      if (v > mx) mx = v
      s += v
    }
    const mean = s / n
    let m2 = 0
    for (let i = 0; i < n; i++) { const x = vals[i * d + j] - mean; m2 += x * x }
    st.min[j] = nan ? NaN : mn; st.max[j] = nan ? NaN : mx; st.mean[j] = mean; st.m2[j] = m2
  }
  return st
}
/** Chan et al. parallel combination of two stats (for the dataset-wide stats). */
function combineStats(a, b) {
  if (!a) return { n: b.n, min: Float64Array.from(b.min), max: Float64Array.from(b.max), mean: Float64Array.from(b.mean), m2: Float64Array.from(b.m2) }
  const n = a.n + b.n
  for (let j = 0; j < a.mean.length; j++) {
    const delta = b.mean[j] - a.mean[j]
    a.m2[j] = a.m2[j] + b.m2[j] + delta * delta * a.n * b.n / n
    a.mean[j] = a.mean[j] + delta * b.n / n
    a.min[j] = (Number.isNaN(a.min[j]) || Number.isNaN(b.min[j])) ? NaN : Math.min(a.min[j], b.min[j])
    a.max[j] = (Number.isNaN(a.max[j]) || Number.isNaN(b.max[j])) ? NaN : Math.max(a.max[j], b.max[j])
  }
  a.n = n
  return a
}

function makeStatsChecker(C, tolRel, counter) {
  const nanEq = (a, b) => Number.isNaN(a) && Number.isNaN(b)
  const meanOk = (s, c) => nanEq(s, c) || Math.abs(s - c) <= Math.max(tolRel * Math.max(Math.abs(s), Math.abs(c)), 1e-9)
  const stdOk = (s, c, mean) => nanEq(s, c) ||
    Math.abs(s - c) <= 10 * Math.max(tolRel * Math.max(Math.abs(s), Math.abs(c)), 1e-9) ||
    Math.abs(s * s - c * c) <= tolRel * tolRel * (mean * mean + c * c)
  /**
   * where: "meta/episodes_stats.jsonl: episode 3" etc.; stored: {min,max,mean,std,count} as read;
   * st: computeStats result; feat: {name, dtype, dimNames}.
   */
  return function check(where, stored, st, feat) {
    const kind = `stats ${where.replace(/ episode \d+.*$/, '')} ${feat.name}`
    if (!stored || typeof stored !== 'object') { C.err(kind, `${where}: no stats for feature '${feat.name}'`); return }
    const d = st.mean.length
    const dimName = (j) => feat.dimNames && feat.dimNames[j] !== undefined ? ` (${feat.dimNames[j]})` : ''
    for (const key of STAT_KEYS) {
      if (stored[key] === undefined || stored[key] === null) { C.err(kind, `${where}: feature '${feat.name}': stats '${key}' missing`); continue }
      const arr = deepFlat(stored[key]).map(statNum)
      if (key === 'count') {
        counter.n++
        if (arr.length !== 1 || arr[0] !== st.n) C.err(kind, `${where}: feature '${feat.name}': count ${fmt(toJsonSafe(stored[key]))} != [${st.n}] (frames recomputed from the data)`)
        continue
      }
      if (arr.length !== d) { C.err(kind, `${where}: feature '${feat.name}': stats '${key}' has ${arr.length} values, the feature has ${d} dimensions`); continue }
      for (let j = 0; j < d; j++) {
        counter.n++
        const s = arr[j]
        if (s === undefined) { C.err(kind, `${where}: feature '${feat.name}' dim ${j}${dimName(j)}: ${key} is not a number: ${fmt(deepFlat(stored[key])[j])}`); continue }
        let ok, c
        if (key === 'min' || key === 'max') {
          c = st[key][j]
          ok = s === c || nanEq(s, c) || (feat.dtype === 'float32' && Math.fround(s) === c)
        } else if (key === 'mean') { c = st.mean[j]; ok = meanOk(s, c) } else {
          c = Math.sqrt(st.m2[j] / st.n); ok = stdOk(s, c, st.mean[j])
        }
        if (!ok) {
          const rel = Math.abs(s - c) / Math.max(Math.abs(s), Math.abs(c))
          const tol = key === 'min' || key === 'max' ? 'exact' : key === 'mean' ? `max(${tolRel}*|x|, 1e-9)` : `10*max(${tolRel}*|x|, 1e-9)`
          C.err(kind, `${where}: feature '${feat.name}' dim ${j}${dimName(j)}: ${key} stored ${fmt(s)} != recomputed ${fmt(c)} (abs diff ${fmt(Math.abs(s - c))}, rel ${fmt(rel)}; tolerance ${tol})`)
        }
      }
    }
  }
}

// -------------------------------------------------------------------------------- main checks
async function validate(args) {
  const C = new Collector(args.maxPer)
  const root = args.dir
  const out = { ok: false, layout: null, episodes: 0, frames: 0, features: {}, errors: [], error_count: 0, warnings: [],
    checked: { episodes: 0, stats_values: 0, rows: 0 } }
  const statsCounter = { n: 0 }
  const checkStats = makeStatsChecker(C, args.tolRel, statsCounter)
  const read = makeReader(root, C)
  const finish = () => {
    C.finish()
    out.errors = C.errors; out.error_count = C.count; out.warnings = C.warnings
    out.checked.stats_values = statsCounter.n
    out.ok = C.count === 0
    return out
  }

  if (!fs.existsSync(root) || !fs.statSync(root).isDirectory()) { C.err('dir', `${root}: not a directory`); return finish() }

  // ------------------------------------------------------------------------- info.json
  let info
  try { info = parseJsonLenient(fs.readFileSync(path.join(root, 'meta/info.json'), 'utf8')) } catch (e) {
    C.err('info', `meta/info.json: cannot read: ${e.message}`); return finish()
  }
  if (!info || typeof info !== 'object' || Array.isArray(info)) { C.err('info', 'meta/info.json: not a JSON object'); return finish() }
  const layout = info.codebase_version
  if (layout !== 'v2.1' && layout !== 'v3.0') { C.err('info', `meta/info.json: codebase_version ${fmt(layout)} is neither "v2.1" nor "v3.0"`); return finish() }
  out.layout = layout
  for (const k of REQUIRED_INFO[layout]) if (!(k in info)) C.err('info keys', `meta/info.json: required key '${k}' missing (${layout})`)
  if (!('video_path' in info)) C.warn(`meta/info.json: no 'video_path' key (LeRobot writes it, null without videos)`)
  if (layout === 'v2.1' && !('total_videos' in info)) C.warn(`meta/info.json: no 'total_videos' key (LeRobot v2.1 writes it)`)
  if (layout === 'v3.0') for (const k of ['total_chunks', 'total_videos']) if (k in info) C.warn(`meta/info.json: '${k}' is a v2.1 key; LeRobot v3.0 drops it`)
  for (const k of ['total_episodes', 'total_frames', 'total_tasks', 'total_chunks', 'total_videos']) {
    if (k in info && !isNonNegInt(info[k])) C.err('info values', `meta/info.json: ${k} = ${fmt(info[k])} is not a non-negative integer`)
  }
  if ('chunks_size' in info && !(isInt(info.chunks_size) && info.chunks_size > 0)) C.err('info values', `meta/info.json: chunks_size = ${fmt(info.chunks_size)} is not a positive integer`)
  if ('fps' in info && !(typeof info.fps === 'number' && info.fps > 0 && Number.isFinite(info.fps))) C.err('info values', `meta/info.json: fps = ${fmt(info.fps)} is not a positive number`)
  if ('data_files_size_in_mb' in info && !(typeof info.data_files_size_in_mb === 'number' && info.data_files_size_in_mb > 0)) C.err('info values', `meta/info.json: data_files_size_in_mb = ${fmt(info.data_files_size_in_mb)} is not a positive number`)
  if ('robot_type' in info && info.robot_type !== null && typeof info.robot_type !== 'string') C.err('info values', `meta/info.json: robot_type ${fmt(info.robot_type)} is neither a string nor null`)
  if ('data_path' in info && typeof info.data_path !== 'string') C.err('info values', `meta/info.json: data_path ${fmt(info.data_path)} is not a string`)
  if ('video_path' in info && info.video_path !== null && typeof info.video_path !== 'string') C.err('info values', `meta/info.json: video_path ${fmt(info.video_path)} is neither a string nor null`)
  if ('splits' in info) {
    const want = `0:${info.total_episodes}`
    if (!info.splits || typeof info.splits !== 'object' || info.splits.train !== want) C.err('info values', `meta/info.json: splits.train = ${fmt(info.splits?.train)}, expected ${JSON.stringify(want)}`)
  }
  const fps = typeof info.fps === 'number' && info.fps > 0 ? info.fps : null
  const chunksSize = isInt(info.chunks_size) && info.chunks_size > 0 ? info.chunks_size : null

  // features
  const features = {}
  if (info.features && typeof info.features === 'object' && !Array.isArray(info.features)) {
    for (const [name, f] of Object.entries(info.features)) {
      const where = `meta/info.json: feature '${name}'`
      if (!f || typeof f !== 'object') { C.err('features', `${where}: not an object`); continue }
      for (const k of ['dtype', 'shape', 'names']) if (!(k in f)) C.err('features', `${where}: key '${k}' missing`)
      const dtypeOk = DTYPES.has(f.dtype)
      if (!dtypeOk) C.err('features', `${where}: dtype ${fmt(f.dtype)} not one of ${[...DTYPES].join(', ')}`)
      const shapeOk = Array.isArray(f.shape) && f.shape.length > 0 && f.shape.every(x => isInt(x) && x > 0)
      if (!shapeOk) C.err('features', `${where}: shape ${fmt(f.shape)} is not a non-empty array of positive integers`)
      out.features[name] = { dtype: f.dtype, shape: f.shape }
      let dimNames = null
      if (shapeOk && f.names !== null && f.names !== undefined) {
        const n = prod(f.shape)
        const lens = (f.dtype === 'video' || f.dtype === 'image') ? [n, f.shape.length] : [n]
        const checkList = (arr, label) => {
          if (!Array.isArray(arr) || !arr.every(x => typeof x === 'string')) { C.err('features', `${where}: ${label} is not a flat array of strings`); return false }
          if (!lens.includes(arr.length)) C.err('features', `${where}: ${label} has ${arr.length} entries, shape ${JSON.stringify(f.shape)} needs ${lens.join(' or ')}`)
          const seen = new Set()
          for (const x of arr) { if (seen.has(x)) C.err('features', `${where}: ${label} has duplicate name ${JSON.stringify(x)}`); seen.add(x) }
          return arr.length === n
        }
        if (Array.isArray(f.names)) { if (checkList(f.names, 'names')) dimNames = f.names } else if (typeof f.names === 'object') {
          const vals = Object.entries(f.names)
          if (vals.length === 0) C.err('features', `${where}: names is an empty object`)
          for (const [k, v] of vals) if (checkList(v, `names.${k}`) && !dimNames) dimNames = v
        } else C.err('features', `${where}: names ${fmt(f.names)} is neither null, an array nor an object`)
      }
      if (dtypeOk && shapeOk) features[name] = { name, dtype: f.dtype, shape: f.shape, n: prod(f.shape), dimNames }
    }
  } else if ('features' in info) C.err('features', 'meta/info.json: features is not an object')
  for (const [name, dtype] of Object.entries(DEFAULT_FEATURES)) {
    const f = info.features?.[name]
    if (!f) C.err('features', `meta/info.json: default feature '${name}' (${dtype} [1]) missing`)
    else if (f.dtype !== dtype || !Array.isArray(f.shape) || f.shape.length !== 1 || f.shape[0] !== 1) {
      C.err('features', `meta/info.json: default feature '${name}' is ${fmt(f.dtype)} ${fmt(f.shape)}, expected ${dtype} [1]`)
    }
  }
  const videoKeys = Object.values(features).filter(f => f.dtype === 'video').map(f => f.name)
  const dataFeatures = Object.values(features).filter(f => f.dtype !== 'video' && f.dtype !== 'image')
  const statFeatures = dataFeatures.filter(f => NUMERIC.has(f.dtype))
  const imageLike = new Set(Object.values(features).filter(f => f.dtype === 'video' || f.dtype === 'image').map(f => f.name))
  if (videoKeys.length && !info.video_path) C.err('info values', `meta/info.json: video features ${videoKeys.join(', ')} but video_path is ${fmt(info.video_path)}`)
  if (layout === 'v2.1' && isNonNegInt(info.total_episodes) && chunksSize) {
    const want = Math.ceil(info.total_episodes / chunksSize)
    if (isNonNegInt(info.total_chunks) && info.total_chunks !== want) C.err('info values', `meta/info.json: total_chunks ${info.total_chunks} != ceil(total_episodes ${info.total_episodes} / chunks_size ${chunksSize}) = ${want}`)
    if (isNonNegInt(info.total_videos) && info.total_videos !== info.total_episodes * videoKeys.length) C.err('info values', `meta/info.json: total_videos ${info.total_videos} != total_episodes x video features = ${info.total_episodes * videoKeys.length}`)
  }
  if (layout === 'v3.0') {
    const noFps = dataFeatures.filter(f => info.features[f.name].fps === undefined).map(f => f.name)
    if (noFps.length) C.warn(`meta/info.json: features without "fps" (LeRobot's v2.1->v3.0 converter adds it to every non-video feature): ${noFps.join(', ')}`)
  }

  // ------------------------------------------------------------------------------ tasks
  const taskByString = new Map()  // task -> task_index
  {
    let list = []  // [{task_index, task, where}]
    if (layout === 'v2.1') {
      const rel = 'meta/tasks.jsonl'
      let text = null
      try { text = fs.readFileSync(path.join(root, rel), 'utf8') } catch { C.err('tasks', `${rel}: missing`) }
      if (text !== null) text.split('\n').forEach((line, i) => {
        if (!line.trim()) return
        let o
        try { o = parseJsonLenient(line) } catch (e) { C.err('tasks', `${rel} line ${i + 1}: not JSON: ${e.message}`); return }
        list.push({ task_index: o?.task_index, task: o?.task, where: `${rel} line ${i + 1}` })
      })
    } else {
      const rel = 'meta/tasks.parquet'
      const t = await read(rel)
      if (t) {
        const ti = t.cols.get('task_index'), ts = t.cols.get('task')
        if (!ti) C.err('tasks', `${rel}: column 'task_index' missing`)
        else if (ti.leafType !== 'INT64' || ti.listDepth !== 0) C.err('tasks', `${rel}: column 'task_index' is ${ti.leafType}${ti.listDepth ? ' list' : ''}, expected INT64`)
        if (!ts) C.err('tasks', `${rel}: column 'task' missing (pandas writes the task-string index as column "task")`)
        else if (ts.leafType !== 'BYTE_ARRAY' || ts.listDepth !== 0) C.err('tasks', `${rel}: column 'task' is ${ts.leafType}${ts.listDepth ? ' list' : ''}, expected BYTE_ARRAY (string)`)
        else if (ts.logical !== 'STRING' && ts.converted !== 'UTF8') C.err('tasks', `${rel}: column 'task' has no STRING/UTF8 annotation`)
        for (const name of t.cols.keys()) if (name !== 'task_index' && name !== 'task') C.warn(`${rel}: extra column '${name}'`)
        let pandas = null
        try { pandas = t.kv.pandas ? JSON.parse(t.kv.pandas) : null } catch { /* reported below */ }
        if (!pandas || !Array.isArray(pandas.index_columns) || !pandas.index_columns.includes('task')) {
          C.err('tasks', `${rel}: key/value metadata "pandas" ${t.kv.pandas === undefined ? 'missing' : 'does not name'} "task" in index_columns; pandas.read_parquet (LeRobot load_tasks) would then give a RangeIndex instead of indexing by task string, and LeRobot's task lookups (tasks.loc[task], tasks.iloc[i].name) break`)
        }
        t.rows.forEach((r, i) => list.push({ task_index: statNum(r.task_index), task: r.task, where: `${rel} row ${i}` }))
      }
    }
    const seenIdx = new Set()
    for (const x of list) {
      if (!isNonNegInt(x.task_index)) { C.err('tasks', `${x.where}: task_index ${fmt(x.task_index)} is not a non-negative integer`); continue }
      if (typeof x.task !== 'string') { C.err('tasks', `${x.where}: task ${fmt(x.task)} is not a string`); continue }
      if (seenIdx.has(x.task_index)) C.err('tasks', `${x.where}: duplicate task_index ${x.task_index}`)
      if (taskByString.has(x.task)) C.err('tasks', `${x.where}: duplicate task ${JSON.stringify(x.task)} (also task_index ${taskByString.get(x.task)})`)
      seenIdx.add(x.task_index)
      if (!taskByString.has(x.task)) taskByString.set(x.task, x.task_index)
    }
    const T = list.length
    if (isNonNegInt(info.total_tasks) && T !== info.total_tasks) C.err('tasks', `${layout === 'v2.1' ? 'meta/tasks.jsonl' : 'meta/tasks.parquet'}: ${T} tasks, info.json total_tasks ${info.total_tasks}`)
    for (const i of seenIdx) if (i >= T) C.err('tasks', `task_index ${i} outside 0..${T - 1} (task indices must be 0..total_tasks-1)`)
  }
  const numTasks = taskByString.size

  // --------------------------------------------------------------------------- episodes
  // episodes: [{episode_index, tasks, length, where, statsWhere, stats, v3: {chunk, file, from, to}}]
  const episodes = []
  if (layout === 'v2.1') {
    const rel = 'meta/episodes.jsonl'
    let text = null
    try { text = fs.readFileSync(path.join(root, rel), 'utf8') } catch { C.err('episodes', `${rel}: missing`) }
    if (text !== null) text.split('\n').forEach((line, i) => {
      if (!line.trim()) return
      let o
      try { o = parseJsonLenient(line) } catch (e) { C.err('episodes', `${rel} line ${i + 1}: not JSON: ${e.message}`); return }
      episodes.push({ episode_index: o?.episode_index, tasks: o?.tasks, length: o?.length, where: `${rel} line ${i + 1}` })
    })
    const srel = 'meta/episodes_stats.jsonl'
    let stext = null
    try { stext = fs.readFileSync(path.join(root, srel), 'utf8') } catch { C.err('episodes_stats', `${srel}: missing`) }
    const statsBy = new Map()
    if (stext !== null) stext.split('\n').forEach((line, i) => {
      if (!line.trim()) return
      let o
      try { o = parseJsonLenient(line) } catch (e) { C.err('episodes_stats', `${srel} line ${i + 1}: not JSON: ${e.message}`); return }
      if (!isNonNegInt(o?.episode_index)) { C.err('episodes_stats', `${srel} line ${i + 1}: episode_index ${fmt(o?.episode_index)} is not a non-negative integer`); return }
      if (statsBy.has(o.episode_index)) C.err('episodes_stats', `${srel} line ${i + 1}: duplicate episode_index ${o.episode_index}`)
      if (!o.stats || typeof o.stats !== 'object') C.err('episodes_stats', `${srel} line ${i + 1}: no 'stats' object`)
      statsBy.set(o.episode_index, { stats: o.stats ?? {}, where: `${srel}: episode ${o.episode_index}` })
    })
    for (const ep of episodes) {
      const s = statsBy.get(ep.episode_index)
      if (s) { ep.stats = (f) => s.stats[f]; ep.statsWhere = s.where; ep.statKeys = Object.keys(s.stats) }
      else if (stext !== null && isNonNegInt(ep.episode_index)) C.err('episodes_stats', `${srel}: no line for episode ${ep.episode_index}`)
    }
    const known = new Set(episodes.map(e => e.episode_index))
    for (const k of statsBy.keys()) if (!known.has(k)) C.err('episodes_stats', `${srel}: episode ${k} is not in meta/episodes.jsonl`)
  } else {
    const files = listParquet(root, 'meta/episodes')
    if (!files.length) C.err('episodes', 'meta/episodes/: no Parquet files')
    const intCols = ['episode_index', 'length', 'data/chunk_index', 'data/file_index', 'dataset_from_index', 'dataset_to_index']
    for (const rel of files) {
      const m = /^meta\/episodes\/chunk-(\d+)\/file-(\d+)\.parquet$/.exec(rel)
      if (!m) C.err('episodes', `${rel}: not named meta/episodes/chunk-XXX/file-XXX.parquet`)
      const t = await read(rel)
      if (!t) continue
      for (const c of [...intCols, 'meta/episodes/chunk_index', 'meta/episodes/file_index']) {
        const col = t.cols.get(c)
        if (!col) { if (c.startsWith('meta/')) C.warn(`${rel}: column '${c}' missing (LeRobot writes it)`); else C.err('episodes cols', `${rel}: column '${c}' missing`); continue }
        if (col.leafType !== 'INT64' || col.listDepth !== 0) C.err('episodes cols', `${rel}: column '${c}' is ${col.leafType}${col.listDepth ? ' list' : ''}, expected INT64 (scalar)`)
      }
      const tc = t.cols.get('tasks')
      if (!tc) C.err('episodes cols', `${rel}: column 'tasks' missing`)
      else if (tc.leafType !== 'BYTE_ARRAY' || tc.listDepth !== 1) C.err('episodes cols', `${rel}: column 'tasks' is ${tc.leafType}${tc.listDepth ? ` (list depth ${tc.listDepth})` : ' (scalar)'}, expected list<string>`)
      for (const f of statFeatures) for (const s of STAT_KEYS) {
        const name = `stats/${f.name}/${s}`
        const col = t.cols.get(name)
        if (!col) { C.err('episodes cols', `${rel}: column '${name}' missing`); continue }
        const okTypes = s === 'count' ? ['INT64'] : ['FLOAT', 'DOUBLE', 'INT64', 'INT32', 'BOOLEAN']
        if (!okTypes.includes(col.leafType) || !(col.listDepth >= 1)) C.err('episodes cols', `${rel}: column '${name}' is ${col.leafType}${col.listDepth ? ' list' : ' (scalar)'}, expected list<${s === 'count' ? 'int64' : 'float64 or float32'}>`)
      }
      for (const name of t.cols.keys()) {
        const sm = /^stats\/(.+)\/([^/]+)$/.exec(name)
        if (sm && !(sm[1] in (info.features ?? {}))) C.err('episodes cols', `${rel}: stats column '${name}' for a feature not in info.json`)
      }
      t.rows.forEach((r, i) => {
        const ep = {
          episode_index: statNum(r.episode_index), tasks: r.tasks, length: statNum(r.length), where: `${rel} row ${i}`, row: r,
          v3: { chunk: statNum(r['data/chunk_index']), file: statNum(r['data/file_index']), from: statNum(r.dataset_from_index), to: statNum(r.dataset_to_index) },
        }
        ep.stats = (f) => {
          const o = {}
          for (const s of STAT_KEYS) o[s] = r[`stats/${f}/${s}`]
          return STAT_KEYS.every(s => o[s] === undefined) ? undefined : o
        }
        ep.statsWhere = `${rel}: episode ${ep.episode_index}`
        ep.statKeys = [...new Set(Object.keys(r).filter(k => k.startsWith('stats/')).map(k => k.slice(6, k.lastIndexOf('/'))))]
        if (m) {
          for (const [c, want] of [['meta/episodes/chunk_index', Number(m[1])], ['meta/episodes/file_index', Number(m[2])]]) {
            if (r[c] !== undefined && statNum(r[c]) !== want) C.err('episodes values', `${rel} row ${i}: ${c} ${fmt(r[c])} != ${want} (the file holding the row)`)
          }
        }
        for (const k of videoKeys) for (const s of ['chunk_index', 'file_index', 'from_timestamp', 'to_timestamp']) {
          if (r[`videos/${k}/${s}`] === undefined) C.err('episodes cols', `${rel} row ${i}: column 'videos/${k}/${s}' missing`)
        }
        episodes.push(ep)
      })
    }
  }
  out.episodes = episodes.length
  // episode record checks
  episodes.forEach((ep, i) => {
    if (!isNonNegInt(ep.episode_index)) C.err('episodes values', `${ep.where}: episode_index ${fmt(ep.episode_index)} is not a non-negative integer`)
    else if (ep.episode_index !== i) C.err('episodes values', `${ep.where}: episode_index ${ep.episode_index}, expected ${i} (episodes must be 0..N-1 in order)`)
    if (!(isInt(ep.length) && ep.length > 0)) C.err('episodes values', `${ep.where}: length ${fmt(ep.length)} is not a positive integer`)
    if (!Array.isArray(ep.tasks) || ep.tasks.length === 0 || !ep.tasks.every(t => typeof t === 'string')) C.err('episodes values', `${ep.where}: tasks ${fmt(toJsonSafe(ep.tasks))} is not a non-empty list of strings`)
    else for (const t of ep.tasks) if (!taskByString.has(t)) C.err('episodes values', `${ep.where}: task ${JSON.stringify(t)} is not in the tasks table`)
    if (ep.statKeys) for (const k of ep.statKeys) if (!(k in (info.features ?? {}))) C.err('episodes values', `${ep.statsWhere}: stats for feature '${k}' that is not in info.json`)
  })
  if (isNonNegInt(info.total_episodes) && episodes.length !== info.total_episodes) C.err('totals', `${layout === 'v2.1' ? 'meta/episodes.jsonl' : 'meta/episodes/'}: ${episodes.length} episodes, info.json total_episodes ${info.total_episodes}`)
  const sumLen = episodes.reduce((s, e) => s + (isInt(e.length) ? e.length : 0), 0)
  if (isNonNegInt(info.total_frames) && sumLen !== info.total_frames) C.err('totals', `sum of episode lengths ${sumLen} != info.json total_frames ${info.total_frames}`)

  // ------------------------------------------------------------------------------- data
  const dataFiles = listParquet(root, 'data')
  if (!dataFiles.length) C.err('data', 'data/: no Parquet files')
  const referenced = new Set()
  const checkedFiles = new Set()
  const fileOffset = new Map()  // v3.0: rel -> global row offset in the concatenation (path order)

  /** Column-level checks of one data file (once per file). */
  const checkFileColumns = (t) => {
    if (checkedFiles.has(t.rel)) return
    checkedFiles.add(t.rel)
    for (const f of dataFeatures) {
      const col = t.cols.get(f.name)
      if (!col) { C.err(`columns ${t.rel}`, `${t.rel}: column '${f.name}' (feature ${f.dtype} ${JSON.stringify(f.shape)} in info.json) missing`); continue }
      const want = PHYS[f.dtype]
      if (col.leafType !== want) C.err(`columns ${t.rel}`, `${t.rel}: column '${f.name}' has Parquet physical type ${col.leafType}, info.json dtype ${f.dtype} needs ${want}`)
      if (f.dtype === 'string' && col.leafType === 'BYTE_ARRAY' && col.logical !== 'STRING' && col.converted !== 'UTF8') C.err(`columns ${t.rel}`, `${t.rel}: column '${f.name}' (string) has no STRING/UTF8 annotation`)
      if (col.listDepth === 0 && f.n > 1) C.err(`columns ${t.rel}`, `${t.rel}: column '${f.name}' is a scalar column, shape ${JSON.stringify(f.shape)} needs a list of ${f.n}`)
      if (col.listDepth > 0 && col.listDepth !== 1 && col.listDepth !== f.shape.length) C.err(`columns ${t.rel}`, `${t.rel}: column '${f.name}' has ${col.listDepth} list levels for shape ${JSON.stringify(f.shape)}`)
    }
    for (const name of t.cols.keys()) if (!features[name] && !(info.features && name in info.features)) C.err(`columns ${t.rel}`, `${t.rel}: column '${name}' is not a feature of info.json`)
  }

  if (layout === 'v3.0') {
    let off = 0
    for (const rel of dataFiles) {
      const t = await read(rel)
      fileOffset.set(rel, off)
      if (t) off += t.rows.length
    }
  }
  let dataStart = 0   // v2.1: rows of the episodes before, as found in the data files
  let prevTo = 0      // v3.0: dataset_to_index of the episode before
  const globalStats = {}
  const globalIncomplete = new Set()  // features whose data could not be read for some episode
  const dumpIndex = args.dump
  for (const [i, ep] of episodes.entries()) {
    const e = ep.episode_index
    if (!isNonNegInt(e) || !(isInt(ep.length) && ep.length > 0)) { if (isInt(ep.length)) dataStart += ep.length; continue }
    const L = ep.length
    const label = `episode ${e}`
    let rel, t, rows
    if (layout === 'v2.1') {
      if (typeof info.data_path !== 'string' || !chunksSize) break
      const p = formatTemplate(info.data_path, { episode_chunk: Math.floor(e / chunksSize), episode_index: e })
      if (p.error) { C.err('data_path', `meta/info.json: data_path ${JSON.stringify(info.data_path)}: ${p.error}`); break }
      rel = p.path
      referenced.add(rel)
      t = await read(rel, `${label}`)
      if (!t) { dataStart += L; for (const f of statFeatures) globalIncomplete.add(f.name); continue }
      rows = t.rows
      if (rows.length !== L) C.err(`rows ${rel}`, `${rel}: ${label}: file has ${rows.length} rows, meta/episodes.jsonl length ${L}`)
      for (const k of videoKeys) {
        const v = formatTemplate(info.video_path ?? '', { episode_chunk: Math.floor(e / chunksSize), episode_index: e, video_key: k })
        if (!v.error && !fs.existsSync(path.join(root, v.path))) C.err('videos', `${label}: video file ${v.path} (feature ${k}) missing`)
      }
    } else {
      const { chunk, file, from, to } = ep.v3
      if (![chunk, file, from, to].every(isNonNegInt)) { C.err('episodes values', `${ep.where}: data/chunk_index ${fmt(chunk)}, data/file_index ${fmt(file)}, dataset_from_index ${fmt(from)}, dataset_to_index ${fmt(to)} are not all non-negative integers`); continue }
      if (chunksSize && file >= chunksSize) C.err('episodes values', `${ep.where}: data/file_index ${file} >= chunks_size ${chunksSize} (LeRobot starts a new chunk after chunks_size files)`)
      if (from !== prevTo) C.err('episodes values', `${ep.where}: dataset_from_index ${from}, expected ${prevTo} (${i ? "the previous episode's dataset_to_index" : '0 for the first episode'})`)
      prevTo = to
      if (to - from !== L) C.err('episodes values', `${ep.where}: dataset_to_index - dataset_from_index = ${to} - ${from} = ${to - from} != length ${L}`)
      if (typeof info.data_path !== 'string') break
      const p = formatTemplate(info.data_path, { chunk_index: chunk, file_index: file })
      if (p.error) { C.err('data_path', `meta/info.json: data_path ${JSON.stringify(info.data_path)}: ${p.error}`); break }
      rel = p.path
      referenced.add(rel)
      t = await read(rel, `${ep.where} (${label})`)
      if (!t) { for (const f of statFeatures) globalIncomplete.add(f.name); continue }
      const o = fileOffset.get(rel) ?? 0
      if (from >= o && to <= o + t.rows.length && to >= from) rows = t.rows.slice(from - o, to - o)
      else {
        C.err(`rows ${rel}`, `${ep.where}: ${label} rows [${from}, ${to}) are not inside ${rel}, which holds global rows [${o}, ${o + t.rows.length}) of the data files concatenated in path order; checking the file's rows with episode_index ${e} instead`)
        rows = t.rows.filter(r => statNum(r.episode_index) === e)
        for (const f of statFeatures) globalIncomplete.add(f.name)
      }
      const withIdx = t.rows.reduce((s, r) => s + (statNum(r.episode_index) === e ? 1 : 0), 0)
      if (withIdx !== L) C.err(`rows ${rel}`, `${rel}: ${withIdx} rows with episode_index ${e}, episode length ${L}`)
      for (const k of videoKeys) {
        const vc = statNum(ep.row[`videos/${k}/chunk_index`]), vf = statNum(ep.row[`videos/${k}/file_index`])
        if (!isNonNegInt(vc) || !isNonNegInt(vf)) continue
        const v = formatTemplate(info.video_path ?? '', { video_key: k, chunk_index: vc, file_index: vf })
        if (!v.error && !fs.existsSync(path.join(root, v.path))) C.err('videos', `${ep.where}: video file ${v.path} (feature ${k}) missing`)
      }
    }
    checkFileColumns(t)
    out.checked.episodes++
    const where = `${rel}: ${label}`

    // per-column extraction and value checks
    const mats = {}
    for (const f of dataFeatures) {
      const col = t.cols.get(f.name)
      if (!col) continue
      const depth = col.listDepth ?? 0
      const numeric = NUMERIC.has(f.dtype)
      const mat = numeric ? new Float64Array(rows.length * f.n) : null
      let good = true
      const kind = `values ${rel} ${f.name}`
      for (let k = 0; k < rows.length; k++) {
        const v = rows[k][f.name]
        if (v === null || v === undefined) { C.err(kind, `${where} row ${k}: '${f.name}' is null`); good = false; continue }
        const flat = []
        if (!flatten(v, depth, flat)) { C.err(kind, `${where} row ${k}: '${f.name}' is not a list`); good = false; continue }
        if (flat.length !== f.n) { C.err(kind, `${where} row ${k}: '${f.name}' has ${flat.length} elements, shape ${JSON.stringify(f.shape)} needs ${f.n}`); good = false; continue }
        for (let j = 0; j < f.n; j++) {
          const x = flat[j]
          let num
          if (x === null || x === undefined) { C.err(kind, `${where} row ${k}: '${f.name}'[${j}] is null`); good = false; continue }
          if (f.dtype === 'string') { if (typeof x !== 'string') { C.err(kind, `${where} row ${k}: '${f.name}' value is not a UTF-8 string`); good = false } continue }
          if (f.dtype === 'bool') num = typeof x === 'boolean' ? (x ? 1 : 0) : undefined
          else if (f.dtype === 'int64') num = typeof x === 'bigint' ? Number(x) : (typeof x === 'number' && isInt(x) ? x : undefined)
          else num = typeof x === 'number' ? x : undefined
          if (num === undefined) { C.err(kind, `${where} row ${k}: '${f.name}'[${j}] = ${fmt(x)} is not a ${f.dtype} value`); good = false; continue }
          mat[k * f.n + j] = num
        }
      }
      if (numeric && good && rows.length) mats[f.name] = mat
    }
    // default columns
    const col = (name) => mats[name]
    const ei = col('episode_index'), fi = col('frame_index'), ix = col('index'), ts = col('timestamp'), ti = col('task_index')
    const seqKind = (c) => `${c} ${rel}`
    if (ei) for (let k = 0; k < rows.length; k++) if (ei[k] !== e) C.err(seqKind('episode_index'), `${where} row ${k}: episode_index ${ei[k]} != ${e}`)
    if (fi) for (let k = 0; k < rows.length; k++) if (fi[k] !== k) C.err(seqKind('frame_index'), `${where} row ${k}: frame_index ${fi[k]}, expected ${k} (0..length-1 in order)`)
    const base = layout === 'v3.0' ? ep.v3.from : dataStart
    if (ix) for (let k = 0; k < rows.length; k++) if (ix[k] !== base + k) C.err(seqKind('index'), `${where} row ${k}: index ${ix[k]}, expected ${base + k} (${layout === 'v3.0' ? 'dataset_from_index + row' : 'rows of the episodes before + row: contiguous over the dataset in episode order'})`)
    if (ts && fps) {
      for (let k = 0; k < rows.length; k++) {
        const frame = fi ? fi[k] : k
        const want = frame / fps
        const dt = Math.abs(ts[k] - want)
        if (!(dt <= TS_TOL)) C.err(seqKind('timestamp'), `${where} row ${k}: timestamp ${fmt(ts[k])} differs from frame_index/fps = ${frame}/${fps} = ${fmt(want)} by ${dt.toPrecision(4)} s (> ${TS_TOL} s)`)
        if (k > 0 && !(ts[k] > ts[k - 1])) C.err(seqKind('timestamp order'), `${where} row ${k}: timestamp ${fmt(ts[k])} not greater than the previous ${fmt(ts[k - 1])}`)
      }
    }
    if (ti && Array.isArray(ep.tasks) && typeof ep.tasks[0] === 'string') {
      const want = taskByString.get(ep.tasks[0])
      for (let k = 0; k < rows.length; k++) {
        if (!(ti[k] >= 0 && ti[k] < numTasks)) C.err(seqKind('task_index'), `${where} row ${k}: task_index ${ti[k]} outside 0..${numTasks - 1}`)
        else if (want !== undefined && ti[k] !== want) C.err(seqKind('task_index'), `${where} row ${k}: task_index ${ti[k]} != ${want}, the index of the episode's first task ${JSON.stringify(ep.tasks[0])}`)
      }
    }
    // stats
    if (!rows.length) for (const f of statFeatures) globalIncomplete.add(f.name)
    else {
      for (const f of statFeatures) {
        const mat = mats[f.name]
        if (!mat) { globalIncomplete.add(f.name); continue }
        const st = computeStats(mat, rows.length, f.n)
        globalStats[f.name] = combineStats(globalStats[f.name], st)
        if (ep.stats) checkStats(ep.statsWhere, ep.stats(f.name), st, f)
      }
    }
    if (dumpIndex === e) {
      const names = [...t.cols.keys()]
      out.episode = { index: e, file: rel, columns: Object.fromEntries(names.map(n => [n, rows.map(r => toJsonSafe(r[n]))])) }
    }
    dataStart += rows.length
  }
  if (dumpIndex !== null && !out.episode) C.err('dump', `--dump-episode ${dumpIndex}: no such episode (or its data could not be read)`)

  // all data files
  let totalRows = 0
  for (const rel of dataFiles) {
    const t = await read(rel)
    if (t) totalRows += t.rows.length
    if (!referenced.has(rel)) C.err('data files', `${rel}: data file not referenced by any episode`)
    else if (t) checkFileColumns(t)
  }
  out.frames = totalRows
  out.checked.rows = totalRows
  if (isNonNegInt(info.total_frames) && totalRows !== info.total_frames) C.err('totals', `data files hold ${totalRows} rows, info.json total_frames ${info.total_frames}`)
  if (totalRows !== sumLen) C.err('totals', `data files hold ${totalRows} rows, sum of episode lengths ${sumLen}`)

  // meta/stats.json
  const statsPath = path.join(root, 'meta/stats.json')
  if (fs.existsSync(statsPath)) {
    let stats = null
    try { stats = parseJsonLenient(fs.readFileSync(statsPath, 'utf8')) } catch (e) { C.err('stats.json', `meta/stats.json: cannot parse: ${e.message}`) }
    if (stats && typeof stats === 'object') {
      for (const f of statFeatures) {
        if (!globalStats[f.name] || globalIncomplete.has(f.name)) { C.warn(`meta/stats.json: feature '${f.name}' not checked: its data could not be read for every episode`); continue }
        checkStats('meta/stats.json', stats[f.name], globalStats[f.name], f)
      }
      for (const k of Object.keys(stats)) if (!(k in (info.features ?? {}))) C.err('stats.json', `meta/stats.json: stats for feature '${k}' that is not in info.json`)
    }
  } else if (layout === 'v3.0') C.warn('meta/stats.json: absent (LeRobot v3.0 writes it; normalisation needs it)')

  return finish()
}

async function main() {
  const args = parseArgs(process.argv.slice(2))
  let out
  try { out = await validate(args) } catch (e) {
    process.stderr.write(`validate_lerobot: internal error: ${e && e.stack ? e.stack : e}\n`)
    process.stdout.write(JSON.stringify({ ok: false, layout: null, episodes: 0, frames: 0, features: {}, errors: [`internal error: ${e && e.message ? e.message : e}`], error_count: 1, warnings: [], checked: { episodes: 0, stats_values: 0, rows: 0 } }) + '\n')
    process.exitCode = 1
    return
  }
  process.stdout.write(JSON.stringify(toJsonSafe(out)) + '\n')
  process.exitCode = out.ok ? 0 : 1
}

main()
