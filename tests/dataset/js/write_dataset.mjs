#!/usr/bin/env node
// write_dataset.mjs: write a synthetic, Open-H-shaped CMR Versius LeRobot dataset with writers
// that are independent of OpenMaster's C++ code (parquet-wasm = arrow-rs/parquet-rs compiled to
// WASM, and hyparquet-writer), plus OUTDIR/expected.json with every value of every Parquet file.
//
// Usage:
//   node write_dataset.mjs OUTDIR [--layout v2.1|v3.0] [--episodes N] [--frames N] [--fps F]
//        [--seed S] [--row-group-rows R] [--episodes-per-file K] [--chunks-size C]
//        [--last-frames M] [--variants A,B,...] [--tasks T]
//
//   --layout            v2.1 (default; one file per episode data/chunk-XXX/episode_XXXXXX.parquet)
//                       or v3.0 (multi-episode data/chunk-XXX/file-XXX.parquet, meta/*.parquet)
//   --episodes N        episodes (default: number of variants for v2.1, 2x that for v3.0)
//   --frames N          frames per episode (default 100)
//   --last-frames M     length of the last episode (default = --frames)
//   --fps F             frames per second written to info.json and used for timestamps (default 30)
//   --seed S            PRNG seed (default 1); same arguments -> byte-identical output
//   --row-group-rows R  max rows per row group (default floor(frames/3), so >= 3 row groups/file)
//   --episodes-per-file K  v3.0 only: episodes per data file (default 2)
//   --chunks-size C     info.json chunks_size (default 1000); v2.1 chunk = episode // C,
//                       v3.0 chunk = file_number // C
//   --variants LIST     comma list of writer variants, cycled over the data files
//                       (default A,B,C,D,E,F,G; see VARIANTS below; X = DELTA_BINARY_PACKED opt-in)
//   --tasks T           number of distinct tasks (default 2); task_index = episode_index % T
//
// Output: the dataset under OUTDIR, OUTDIR/expected.json, and ONE line of JSON on stdout that
// says which data file got which codec / page version / dictionary setting / row groups.
// No network access; values are deterministic functions of the arguments.
//
// expected.json = {layout, seed, fps, ..., files: {"<relative path>": {kind: "data"|"meta",
//   variant, num_rows, num_row_groups, row_group_rows, columns: {"<name>": [values...]}}}}
// Floats are the exact float32 values written (as doubles; parse with strtod then cast to float
// for a bit-exact compare). int64 values are JSON numbers (all < 2^53). No NaN/Inf and no
// negative zeros are written.

import fs from 'node:fs'
import path from 'node:path'
import { pathToFileURL } from 'node:url'
import * as arrow from 'apache-arrow'
import * as pw from 'parquet-wasm/node'
import { parquetWriteBuffer } from 'hyparquet-writer'
import {
  mulberry32, inspectFile, summarize, parseCompactStruct, field, patchZigzagInPlace,
  footerRange, ENCODING, toJsonSafe,
} from './lib/common.mjs'

// ----------------------------------------------------------------------------------- variants
// Each data file is written with one variant (cycled by file number).
//   dict: 'all'        dictionary on for every column (lists, timestamp, int64)
//         'int64'      dictionary only on the int64 scalar columns, floats PLAIN
//         'floats'     dictionary on lists + timestamp, int64 columns PLAIN
//         'none'       PLAIN everywhere
//         'fallback'   dictionary on, but a tiny dictionary page limit, so high-cardinality
//                      chunks start with dictionary pages and switch to PLAIN pages mid-chunk
//   fallbackEncoding: encoding used when not dictionary-encoded (PLAIN unless said otherwise;
//                      arrow-rs would pick DELTA_BINARY_PACKED for int64 with writer version 2)
export const VARIANTS = {
  A: { writer: 'parquet-wasm', codec: 'SNAPPY', page: 'v1', dict: 'all', leaf: 'element', list: 'list', stats: 'page',
    note: 'pyarrow-like defaults: snappy, data page v1, dictionary everywhere, page statistics' },
  B: { writer: 'parquet-wasm', codec: 'ZSTD', page: 'v2', dict: 'int64', leaf: 'element', list: 'list', stats: 'chunk',
    note: 'zstd, data page v2, dictionary on int64 scalars only, floats PLAIN' },
  C: { writer: 'parquet-wasm', codec: 'UNCOMPRESSED', page: 'v1', dict: 'none', leaf: 'item', list: 'list', stats: 'chunk',
    smallPages: true, note: 'uncompressed, v1, PLAIN only, old "item" leaf name, many small pages per chunk' },
  D: { writer: 'parquet-wasm', codec: 'SNAPPY', page: 'v2', dict: 'fallback', leaf: 'element', list: 'fixed_size_list', stats: 'page',
    note: 'snappy, v2, dictionary with PLAIN fallback mid-chunk, Arrow fixed_size_list<100> (HF Sequence)' },
  E: { writer: 'parquet-wasm', codec: 'ZSTD', page: 'v1', dict: 'all', leaf: 'element', list: 'list', stats: 'none',
    legacyPlainDictionary: true,
    note: 'zstd, v1, legacy PLAIN_DICTIONARY encoding ids (patched in place), no statistics' },
  F: { writer: 'parquet-wasm', codec: 'GZIP', page: 'v1', dict: 'floats', leaf: 'element', list: 'list', stats: 'page',
    note: 'gzip, v1, dictionary on float columns only, int64 PLAIN' },
  G: { writer: 'hyparquet-writer', codec: 'SNAPPY', page: 'v2', dict: 'auto', leaf: 'element', list: 'list', stats: 'chunk',
    required: true,
    note: 'second writer (hyparquet-writer): snappy, v2 pages, all columns REQUIRED (no def levels for scalars, list max_def 1)' },
  X: { writer: 'parquet-wasm', codec: 'SNAPPY', page: 'v2', dict: 'none', leaf: 'element', list: 'list', stats: 'chunk',
    fallbackEncoding: 'DELTA_BINARY_PACKED',
    note: 'opt-in only: arrow-rs writer-version-2 defaults, int64 columns DELTA_BINARY_PACKED' },
}
const DEFAULT_VARIANTS = ['A', 'B', 'C', 'D', 'E', 'F', 'G']

// ------------------------------------------------------------------------------- Versius names
const HAND_FIELDS = ['x', 'y', 'z', 'quat_x', 'quat_y', 'quat_z', 'quat_w', 'clutchBtn', 'energyBtn',
  'thumbstickBtn', 'pince', 'thumbstick_x', 'thumbstick_y']
export const WIDTH = 100
const ACTION_NAMES = [
  ...HAND_FIELDS.map(f => `${f}_left`), ...HAND_FIELDS.map(f => `${f}_right`),
]
const STATE_NAMES = [
  'haptic_left_armengageable', 'haptic_right_armengageable',
  ...[0, 1, 2, 3, 4].map(i => `arm_${i}_color`), ...[0, 1, 2, 3, 4].map(i => `arm_${i}_instrtype`),
  'translationscaling', 'rotationscaling', 'electroSurgeryMode_left', 'electroSurgeryMode_right',
  'hapticengaged_left', 'hapticengaged_right', 'icgmode', 'icgenabled',
  'armlinkedtohaptic_left', 'armlinkedtohaptic_right', 'instrtype_left', 'instrtype_right',
]
const pad = (names) => [...names, ...Array.from({ length: WIDTH - names.length }, (_, i) => `pad_${names.length + i}`)]
const TASK_NAMES = [
  'cholecystectomy', 'hysterectomy', 'inguinal_hernia', 'prostatectomy', 'dry_box', 'peg_transfer',
]

// ------------------------------------------------------------------------------------ arguments
function parseArgs(argv) {
  const a = { layout: 'v2.1', frames: 100, fps: 30, seed: 1, episodesPerFile: 2, chunksSize: 1000, tasks: 2 }
  const rest = []
  for (let i = 0; i < argv.length; i++) {
    const k = argv[i]
    const next = () => { if (i + 1 >= argv.length) throw new Error(`missing value for ${k}`); return argv[++i] }
    const int = () => { const v = Number(next()); if (!Number.isInteger(v)) throw new Error(`${k} needs an integer`); return v }
    switch (k) {
      case '--layout': a.layout = next(); break
      case '--episodes': a.episodes = int(); break
      case '--frames': a.frames = int(); break
      case '--last-frames': a.lastFrames = int(); break
      case '--fps': a.fps = Number(next()); break
      case '--seed': a.seed = int(); break
      case '--row-group-rows': a.rowGroupRows = int(); break
      case '--episodes-per-file': a.episodesPerFile = int(); break
      case '--chunks-size': a.chunksSize = int(); break
      case '--variants': a.variants = next().split(',').map(s => s.trim()).filter(Boolean); break
      case '--tasks': a.tasks = int(); break
      case '-h': case '--help': a.help = true; break
      default:
        if (k.startsWith('--')) throw new Error(`unknown option ${k}`)
        rest.push(k)
    }
  }
  if (a.help) return a
  if (rest.length !== 1) throw new Error('usage: write_dataset.mjs OUTDIR [options]')
  a.outdir = rest[0]
  if (a.layout !== 'v2.1' && a.layout !== 'v3.0') throw new Error('--layout must be v2.1 or v3.0')
  a.variants ??= DEFAULT_VARIANTS
  for (const v of a.variants) if (!VARIANTS[v]) throw new Error(`unknown variant ${v}`)
  a.episodes ??= a.layout === 'v2.1' ? a.variants.length : a.variants.length * a.episodesPerFile
  a.lastFrames ??= a.frames
  a.rowGroupRows ??= Math.max(1, Math.floor(a.frames / 3))
  if (a.frames < 1 || a.lastFrames < 1 || a.episodes < 1 || a.rowGroupRows < 1 || a.episodesPerFile < 1 ||
    a.tasks < 1 || a.chunksSize < 1 || !(a.fps > 0)) throw new Error('all counts must be positive')
  return a
}

// ---------------------------------------------------------------------------------- generation
const f32 = Math.fround

/**
 * One episode of Versius-like telemetry. Returns typed columns:
 * action/state: Float32Array(length*100) row-major; timestamp: Float32Array; ints: Array<number>.
 */
export function genEpisode(rng, { episodeIndex, length, fps, globalStart, taskIndex }) {
  const action = new Float32Array(length * WIDTH)
  const state = new Float32Array(length * WIDTH)
  const timestamp = new Float32Array(length)
  const r = (lo, hi) => lo + (hi - lo) * rng()

  // per-episode constants
  const armColor = [1, 2, 3, 4, 5]
  const armInstr = [3, 7, 7, 12, 0].map(v => (v + episodeIndex) % 14)
  const transScales = [f32(0.333), 0.5, 1.0]
  const rotScales = [1.0, 1.5, 2.0]
  const ts0 = transScales[episodeIndex % 3], rs0 = rotScales[episodeIndex % 3]
  const scaleSwitch = episodeIndex % 2 === 1 ? Math.floor(length / 2) : -1 // scaling change mid-episode
  const notEngageableFrames = episodeIndex % 3 === 2 ? Math.min(5, length) : 0

  const hands = [0, 1].map(h => ({
    base: [r(-0.12, 0.12) + (h ? 0.1 : -0.1), r(-0.05, 0.05), r(0.25, 0.35)],
    amp: [r(0.01, 0.04), r(0.01, 0.04), r(0.005, 0.02)],
    freq: [r(0.1, 0.6), r(0.1, 0.6), r(0.1, 0.6)],
    phase: [r(0, 6.28), r(0, 6.28), r(0, 6.28)],
    axis: (() => { const v = [r(-1, 1), r(-1, 1), r(-1, 1)]; const n = Math.hypot(...v) || 1; return v.map(x => x / n) })(),
    angAmp: r(0.1, 0.6), angFreq: r(0.1, 0.5), angPhase: r(0, 6.28),
    gripFreq: r(0.2, 1.0), gripPhase: r(0, 6.28),
    offset: [0, 0, 0],
    engaged: true, sinceChange: 0, clutchLeft: 0, pressLeft: 0, grip: 0.5,
    arm: h ? 2 : 1,
    energyLeft: 0,
  }))

  for (let t = 0; t < length; t++) {
    const time = t / fps
    timestamp[t] = time // stored as float32 (non-representable for most t)
    const a = action.subarray(t * WIDTH, (t + 1) * WIDTH)
    const s = state.subarray(t * WIDTH, (t + 1) * WIDTH)
    const engageable = t >= notEngageableFrames
    for (let h = 0; h < 2; h++) {
      const H = hands[h]
      // engagement state machine: random clutch releases of 6..20 frames
      H.sinceChange++
      if (!engageable) { H.engaged = false; H.clutchLeft = 0 }
      else if (H.engaged) {
        if (H.sinceChange > 12 && rng() < 1 / 45) { H.engaged = false; H.sinceChange = 0; H.clutchLeft = 6 + Math.floor(rng() * 15); H.pressLeft = 3 }
      } else if (H.clutchLeft > 0) {
        H.clutchLeft--
        // the hand re-centres while clutched
        for (let k = 0; k < 3; k++) H.offset[k] += (-H.offset[k] * 0.15) + r(-0.002, 0.002) + (k === 0 ? (h ? -0.003 : 0.003) : 0)
        if (H.clutchLeft === 0) { H.engaged = true; H.sinceChange = 0 }
      } else { H.engaged = true; H.sinceChange = 0 }
      const o = h * 13
      for (let k = 0; k < 3; k++) {
        a[o + k] = H.base[k] + H.offset[k] + H.amp[k] * Math.sin(2 * Math.PI * H.freq[k] * time + H.phase[k]) + r(-1e-4, 1e-4)
      }
      const ang = H.angAmp * Math.sin(2 * Math.PI * H.angFreq * time + H.angPhase)
      const sn = Math.sin(ang / 2)
      a[o + 3] = H.axis[0] * sn; a[o + 4] = H.axis[1] * sn; a[o + 5] = H.axis[2] * sn; a[o + 6] = Math.cos(ang / 2)
      a[o + 7] = H.pressLeft > 0 ? 1 : 0
      if (H.pressLeft > 0) H.pressLeft--
      if (H.energyLeft > 0) H.energyLeft--
      else if (H.engaged && rng() < 1 / 150) H.energyLeft = 4 + Math.floor(rng() * 8)
      a[o + 8] = H.energyLeft > 0 ? 1 : 0
      a[o + 9] = (t % 97) < 2 && h === 0 ? 1 : 0
      // grip held while clutched; quantised to 1/64 (exactly representable)
      if (H.engaged) H.grip = Math.min(1, Math.max(0, Math.round((0.5 + 0.5 * Math.sin(2 * Math.PI * H.gripFreq * time + H.gripPhase)) * 64) / 64))
      a[o + 10] = H.grip
      const stick = (t % 53) >= 45 && h === 1
      a[o + 11] = stick ? 0.25 * (1 + (t % 3)) : 0 // exactly representable
      a[o + 12] = stick && t % 4 ? -0.1 * (t % 4) : 0 // non-representable (0.1); never -0
      // state
      s[h] = engageable ? 1 : 0
      s[14 + h] = (episodeIndex + h) % 2
      s[16 + h] = H.engaged ? 1 : 0
      s[20 + h] = engageable ? H.arm : -1
      s[22 + h] = engageable ? armInstr[H.arm] : 0
    }
    for (let i = 0; i < 5; i++) { s[2 + i] = armColor[i]; s[7 + i] = armInstr[i] }
    const sw = scaleSwitch >= 0 && t >= scaleSwitch
    s[12] = sw ? transScales[(episodeIndex + 1) % 3] : ts0
    s[13] = sw ? rotScales[(episodeIndex + 1) % 3] : rs0
    s[18] = 0; s[19] = episodeIndex % 4 === 3 ? 1 : 0
  }
  // no negative zeros anywhere (JSON cannot tell -0 from 0; a bit-exact C++ compare could)
  for (const arr of [action, state, timestamp]) for (let i = 0; i < arr.length; i++) if (Object.is(arr[i], -0)) arr[i] = 0
  const idx = (f) => Array.from({ length }, (_, t) => f(t))
  return {
    action, state, timestamp,
    frame_index: idx(t => t),
    episode_index: idx(() => episodeIndex),
    index: idx(t => globalStart + t),
    task_index: idx(() => taskIndex),
    length,
  }
}

function concatEpisodes(eps) {
  const n = eps.reduce((s, e) => s + e.length, 0)
  const out = { action: new Float32Array(n * WIDTH), state: new Float32Array(n * WIDTH), timestamp: new Float32Array(n),
    frame_index: [], episode_index: [], index: [], task_index: [], length: n }
  let off = 0
  for (const e of eps) {
    out.action.set(e.action, off * WIDTH); out.state.set(e.state, off * WIDTH); out.timestamp.set(e.timestamp, off)
    for (const k of ['frame_index', 'episode_index', 'index', 'task_index']) out[k].push(...e[k])
    off += e.length
  }
  return out
}

export const rowsOf = (flat, n) => Array.from({ length: n }, (_, i) => Array.from(flat.subarray(i * WIDTH, (i + 1) * WIDTH)))
export const INT_COLS = ['frame_index', 'episode_index', 'index', 'task_index']
const DATA_COLS = ['action', 'observation.state', 'timestamp', ...INT_COLS]

// --------------------------------------------------------------------------------- parquet I/O
function arrowListVector(flat, n, variant) {
  const child = arrow.makeData({ type: new arrow.Float32(), length: n * WIDTH, nullCount: 0, data: flat })
  const childField = new arrow.Field(variant.leaf, new arrow.Float32(), !variant.required)
  if (variant.list === 'fixed_size_list') {
    return arrow.makeVector(arrow.makeData({ type: new arrow.FixedSizeList(WIDTH, childField), length: n, nullCount: 0, child }))
  }
  const offsets = new Int32Array(n + 1)
  for (let i = 0; i <= n; i++) offsets[i] = i * WIDTH
  return arrow.makeVector(arrow.makeData({ type: new arrow.List(childField), length: n, nullCount: 0, valueOffsets: offsets, child }))
}

function hfMetadata(features) {
  // what HF datasets stores under the "huggingface" key (features as Value/Sequence)
  const hf = {}
  for (const [k, f] of Object.entries(features)) {
    if (f.shape.length === 1 && f.shape[0] === 1) hf[k] = { dtype: f.dtype, _type: 'Value' }
    else hf[k] = { feature: { dtype: f.dtype, _type: 'Value' }, length: f.shape[0], _type: 'Sequence' }
  }
  return JSON.stringify({ info: { features: hf } })
}

/** Build writer properties for parquet-wasm from a variant. */
function wasmProps(variant, rowGroupRows, kv) {
  let b = new pw.WriterPropertiesBuilder()
    .setCompression(pw.Compression[variant.codec])
    .setWriterVersion(variant.page === 'v2' ? pw.WriterVersion.V2 : pw.WriterVersion.V1)
    .setMaxRowGroupSize(rowGroupRows)
    .setCreatedBy('parquet-rs (parquet-wasm 0.8.0) via OpenMaster write_dataset.mjs')
    .setStatisticsEnabled({ none: pw.EnabledStatistics.None, chunk: pw.EnabledStatistics.Chunk, page: pw.EnabledStatistics.Page }[variant.stats])
    .setEncoding(pw.Encoding[variant.fallbackEncoding ?? 'PLAIN'])
  if (variant.fallbackEncoding === 'DELTA_BINARY_PACKED') {
    // only the int64 columns can take DELTA_BINARY_PACKED; floats stay PLAIN
    b = b.setEncoding(pw.Encoding.PLAIN)
    for (const c of INT_COLS) b = b.setColumnEncoding(c, pw.Encoding.DELTA_BINARY_PACKED)
  }
  // Per-column settings only work for top-level (non-nested) columns: parquet-wasm turns the
  // column string into a one-part ColumnPath, so list leaves are steered by the global switch.
  switch (variant.dict) {
    case 'all': case 'auto': b = b.setDictionaryEnabled(true); break
    case 'none': b = b.setDictionaryEnabled(false); break
    case 'int64':
      b = b.setDictionaryEnabled(false)
      for (const c of INT_COLS) b = b.setColumnDictionaryEnabled(c, true)
      break
    case 'floats':
      b = b.setDictionaryEnabled(true)
      for (const c of INT_COLS) b = b.setColumnDictionaryEnabled(c, false)
      break
    case 'fallback': b = b.setDictionaryEnabled(true).setDictionaryPageSizeLimit(256); break
    default: throw new Error(`bad dict ${variant.dict}`)
  }
  if (variant.smallPages) b = b.setDataPageSizeLimit(1024).setWriteBatchSize(64)
  if (kv) b = b.setKeyValueMetadata(new Map(Object.entries(kv)))
  return b.build()
}

/** Write the data columns with one variant. Returns Uint8Array of the file. */
export function writeDataFile(cols, variant, rowGroupRows, kv) {
  const n = cols.length
  if (variant.writer === 'hyparquet-writer') {
    const listSchema = (name) => [
      { name, repetition_type: variant.required ? 'REQUIRED' : 'OPTIONAL', converted_type: 'LIST', logical_type: { type: 'LIST' }, num_children: 1 },
      { name: 'list', repetition_type: 'REPEATED', num_children: 1 },
      { name: variant.leaf, type: 'FLOAT', repetition_type: variant.required ? 'REQUIRED' : 'OPTIONAL' },
    ]
    const rep = variant.required ? 'REQUIRED' : 'OPTIONAL'
    const schema = [
      { name: 'root', num_children: DATA_COLS.length },
      ...listSchema('action'), ...listSchema('observation.state'),
      { name: 'timestamp', type: 'FLOAT', repetition_type: rep },
      ...INT_COLS.map(name => ({ name, type: 'INT64', repetition_type: rep })),
    ]
    const columnData = [
      { name: 'action', data: rowsOf(cols.action, n) },
      { name: 'observation.state', data: rowsOf(cols.state, n) },
      { name: 'timestamp', data: cols.timestamp },
      ...INT_COLS.map(name => ({ name, data: BigInt64Array.from(cols[name], BigInt) })),
    ]
    const buf = parquetWriteBuffer({
      columnData, schema, codec: variant.codec, statistics: variant.stats !== 'none', rowGroupSize: rowGroupRows,
      kvMetadata: Object.entries(kv ?? {}).map(([key, value]) => ({ key, value })),
      createdBy: 'hyparquet-writer 0.17.0 via OpenMaster write_dataset.mjs',
    })
    return new Uint8Array(buf)
  }
  const fields = [
    new arrow.Field('action', arrowListVector(cols.action, n, variant).type, !variant.required),
    new arrow.Field('observation.state', arrowListVector(cols.state, n, variant).type, !variant.required),
    new arrow.Field('timestamp', new arrow.Float32(), !variant.required),
    ...INT_COLS.map(c => new arrow.Field(c, new arrow.Int64(), !variant.required)),
  ]
  const table = new arrow.Table(new arrow.Schema(fields), {
    action: arrowListVector(cols.action, n, variant),
    'observation.state': arrowListVector(cols.state, n, variant),
    timestamp: arrow.makeVector(cols.timestamp),
    ...Object.fromEntries(INT_COLS.map(c => [c, arrow.makeVector(BigInt64Array.from(cols[c], BigInt))])),
  })
  const wt = pw.Table.fromIPCStream(arrow.tableToIPC(table, 'stream'))
  let bytes = pw.writeParquet(wt, wasmProps(variant, rowGroupRows, kv))
  bytes = new Uint8Array(bytes) // copy out of WASM memory
  if (variant.legacyPlainDictionary) bytes = patchLegacyDictionary(bytes)
  return bytes
}

/**
 * Rewrite the encoding ids the way parquet-format 1.0 writers (old parquet-mr / pyarrow
 * version='1.0') did: dictionary pages and dictionary-encoded data pages say PLAIN_DICTIONARY (2)
 * instead of PLAIN (0) / RLE_DICTIONARY (8). All are one-byte varints, so the patch is in place
 * (page headers are never compressed). The footer's encodings lists and encoding_stats follow.
 */
function patchLegacyDictionary(bytes) {
  const b = new Uint8Array(bytes)
  const { start } = footerRange(b)
  const fmd = parseCompactStruct(b, start)
  for (const rg of field(fmd.fields, 4).elems) {
    for (const cc of field(rg.fields, 1).elems) {
      const md = field(cc.fields, 3).fields
      const dictOff = field(md, 11)
      const dataOff = Number(field(md, 9).value)
      const total = Number(field(md, 7).value)
      let p = dictOff ? Number(dictOff.value) : dataOff
      const end = p + total
      let touched = false
      while (p < end) {
        const ph = parseCompactStruct(b, p)
        const type = Number(field(ph.fields, 1).value)
        const size = Number(field(ph.fields, 3).value)
        if (type === 2) { // DICTIONARY_PAGE: DictionaryPageHeader.encoding (field 2)
          const enc = field(field(ph.fields, 7).fields, 2)
          if (Number(enc.value) === ENCODING.PLAIN) { patchZigzagInPlace(b, enc, ENCODING.PLAIN_DICTIONARY); touched = true }
        } else if (type === 0) { // DATA_PAGE: DataPageHeader.encoding (field 2)
          const enc = field(field(ph.fields, 5).fields, 2)
          if (Number(enc.value) === ENCODING.RLE_DICTIONARY) { patchZigzagInPlace(b, enc, ENCODING.PLAIN_DICTIONARY); touched = true }
        }
        p = ph.end + size
      }
      if (!touched) continue
      // ColumnMetaData.encodings (field 2): RLE_DICTIONARY -> PLAIN_DICTIONARY
      for (const e of field(md, 2).elems) if (Number(e.value) === ENCODING.RLE_DICTIONARY) patchZigzagInPlace(b, { vstart: e.vstart, vend: e.vend }, ENCODING.PLAIN_DICTIONARY)
      // ColumnMetaData.encoding_stats (field 13): {1 page_type, 2 encoding, 3 count}
      const es = field(md, 13)
      if (es) {
        for (const s of es.elems) {
          const pt = Number(field(s.fields, 1).value), enc = field(s.fields, 2)
          if ((pt === 2 && Number(enc.value) === ENCODING.PLAIN) || (pt === 0 && Number(enc.value) === ENCODING.RLE_DICTIONARY)) {
            patchZigzagInPlace(b, enc, ENCODING.PLAIN_DICTIONARY)
          }
        }
      }
    }
  }
  return b
}

/** Write a small metadata Parquet file (pyarrow-like: snappy, v1, dictionary). */
function writeMetaFile(table, kv) {
  const wt = pw.Table.fromIPCStream(arrow.tableToIPC(table, 'stream'))
  let b = new pw.WriterPropertiesBuilder().setCompression(pw.Compression.SNAPPY)
    .setWriterVersion(pw.WriterVersion.V1).setDictionaryEnabled(true).setEncoding(pw.Encoding.PLAIN)
    .setCreatedBy('parquet-rs (parquet-wasm 0.8.0) via OpenMaster write_dataset.mjs')
  if (kv) b = b.setKeyValueMetadata(new Map(Object.entries(kv)))
  return new Uint8Array(pw.writeParquet(wt, b.build()))
}

/**
 * The "pandas" key/value metadata pyarrow writes for DataFrame.to_parquet() of a frame with the
 * string index "task" and one int64 column "task_index". Without it pandas.read_parquet (LeRobot's
 * load_tasks) returns a RangeIndex and a plain "task" column, and LeRobot's tasks.loc[task] /
 * tasks.iloc[i].name lookups break.
 */
const TASKS_PANDAS_METADATA = JSON.stringify({
  index_columns: ['task'],
  column_indexes: [{ name: null, field_name: null, pandas_type: 'unicode', numpy_type: 'object', metadata: { encoding: 'UTF-8' } }],
  columns: [
    { name: 'task_index', field_name: 'task_index', pandas_type: 'int64', numpy_type: 'int64', metadata: null },
    { name: 'task', field_name: 'task', pandas_type: 'unicode', numpy_type: 'object', metadata: null },
  ],
  creator: { library: 'OpenMaster write_dataset.mjs', version: '0' },
  pandas_version: '2.2.3',
})

// ----------------------------------------------------------------------------------- statistics
function featureStats(cols, n) {
  const vec = (flat) => {
    const st = { min: [], max: [], mean: [], std: [], count: [n] }
    for (let j = 0; j < WIDTH; j++) {
      let mn = Infinity, mx = -Infinity, s = 0, s2 = 0
      for (let i = 0; i < n; i++) { const v = flat[i * WIDTH + j]; mn = Math.min(mn, v); mx = Math.max(mx, v); s += v; s2 += v * v }
      const mean = s / n
      st.min.push(mn); st.max.push(mx); st.mean.push(mean); st.std.push(Math.sqrt(Math.max(0, s2 / n - mean * mean)))
    }
    return st
  }
  const scal = (arr) => {
    let mn = Infinity, mx = -Infinity, s = 0, s2 = 0
    for (const v of arr) { mn = Math.min(mn, v); mx = Math.max(mx, v); s += v; s2 += v * v }
    const mean = s / n
    return { min: [mn], max: [mx], mean: [mean], std: [Math.sqrt(Math.max(0, s2 / n - mean * mean))], count: [n] }
  }
  return {
    action: vec(cols.action), 'observation.state': vec(cols.state), timestamp: scal(cols.timestamp),
    ...Object.fromEntries(INT_COLS.map(c => [c, scal(cols[c])])),
  }
}

// ------------------------------------------------------------------------------------------ main
function main() {
  let args
  try { args = parseArgs(process.argv.slice(2)) } catch (e) { process.stderr.write(`write_dataset: ${e.message}\n`); process.exit(2) }
  if (args.help) {
    process.stdout.write(fs.readFileSync(new URL(import.meta.url)).toString().split('\n').filter(l => l.startsWith('//')).map(l => l.slice(3)).join('\n') + '\n')
    return
  }
  const { outdir, layout, fps } = args
  fs.mkdirSync(outdir, { recursive: true })
  const rng = mulberry32(args.seed)

  // features (info.json)
  const features = {
    action: { dtype: 'float32', shape: [WIDTH], names: pad(ACTION_NAMES) },
    'observation.state': { dtype: 'float32', shape: [WIDTH], names: pad(STATE_NAMES) },
    timestamp: { dtype: 'float32', shape: [1], names: null },
    frame_index: { dtype: 'int64', shape: [1], names: null },
    episode_index: { dtype: 'int64', shape: [1], names: null },
    index: { dtype: 'int64', shape: [1], names: null },
    task_index: { dtype: 'int64', shape: [1], names: null },
  }
  const kv = { huggingface: hfMetadata(features) }

  // episodes
  const numTasks = Math.min(args.tasks, args.episodes)
  const tasks = Array.from({ length: numTasks }, (_, i) =>
    `${TASK_NAMES[i % TASK_NAMES.length]}${i >= TASK_NAMES.length ? `_${Math.floor(i / TASK_NAMES.length)}` : ''}: synthetic Versius console telemetry`)
  const episodes = []
  let g = 0
  for (let e = 0; e < args.episodes; e++) {
    const length = e === args.episodes - 1 ? args.lastFrames : args.frames
    const ep = genEpisode(rng, { episodeIndex: e, length, fps, globalStart: g, taskIndex: e % numTasks })
    episodes.push(ep)
    g += length
  }
  const totalFrames = g

  // group episodes into data files
  const groups = []
  if (layout === 'v2.1') episodes.forEach((ep, e) => groups.push({ eps: [e] }))
  else for (let e = 0; e < episodes.length; e += args.episodesPerFile) groups.push({ eps: episodes.slice(e, e + args.episodesPerFile).map((_, k) => e + k) })

  const expected = {
    tool: 'write_dataset.mjs', layout, seed: args.seed, fps, episodes: args.episodes, frames: args.frames,
    last_frames: args.lastFrames, row_group_rows: args.rowGroupRows, total_frames: totalFrames,
    variants: Object.fromEntries(args.variants.map(v => [v, VARIANTS[v]])),
    files: {},
  }
  const summary = { outdir, layout, files: {} }
  const episodeMeta = []

  groups.forEach((grp, fileNo) => {
    const variant = VARIANTS[args.variants[fileNo % args.variants.length]]
    const vname = args.variants[fileNo % args.variants.length]
    const cols = concatEpisodes(grp.eps.map(e => episodes[e]))
    let rel
    if (layout === 'v2.1') {
      const e = grp.eps[0]
      rel = `data/chunk-${String(Math.floor(e / args.chunksSize)).padStart(3, '0')}/episode_${String(e).padStart(6, '0')}.parquet`
    } else {
      const chunk = Math.floor(fileNo / args.chunksSize), file = fileNo % args.chunksSize
      rel = `data/chunk-${String(chunk).padStart(3, '0')}/file-${String(file).padStart(3, '0')}.parquet`
      let from = cols.index[0]
      for (const e of grp.eps) {
        const ep = episodes[e]
        episodeMeta.push({ episode_index: e, length: ep.length, chunk, file, from, to: from + ep.length, task: tasks[ep.task_index[0]] })
        from += ep.length
      }
    }
    const bytes = writeDataFile(cols, variant, args.rowGroupRows, kv)
    fs.mkdirSync(path.dirname(path.join(outdir, rel)), { recursive: true })
    fs.writeFileSync(path.join(outdir, rel), bytes)

    // check the writer did what we asked (row groups), from the file's own footer
    const info = inspectFile(bytes)
    const s = summarize(info)
    const wantGroups = Math.ceil(cols.length / args.rowGroupRows)
    if (info.row_groups.length !== wantGroups || info.num_rows !== cols.length) {
      throw new Error(`${rel}: expected ${wantGroups} row groups / ${cols.length} rows, got ${info.row_groups.length} / ${info.num_rows}`)
    }
    const n = cols.length
    expected.files[rel] = {
      kind: 'data', variant: vname, episodes: grp.eps,
      num_rows: n, num_row_groups: wantGroups,
      row_group_rows: Array.from({ length: wantGroups }, (_, i) => Math.min(args.rowGroupRows, n - i * args.rowGroupRows)),
      columns: {
        action: rowsOf(cols.action, n),
        'observation.state': rowsOf(cols.state, n),
        timestamp: Array.from(cols.timestamp),
        ...Object.fromEntries(INT_COLS.map(c => [c, cols[c]])),
      },
    }
    summary.files[rel] = {
      variant: vname, writer: variant.writer, codec: variant.codec, page: variant.page, dict: variant.dict,
      list: variant.list, leaf: variant.leaf, required: !!variant.required, stats: variant.stats,
      row_groups: s.row_groups, page_types: s.page_types, encodings: s.encodings,
      dictionary_columns: s.dictionary_columns.length, max_data_pages_per_chunk: s.max_data_pages_per_chunk,
    }
  })

  // ------------------------------------------------------------------------------ meta files
  const metaDir = path.join(outdir, 'meta')
  fs.mkdirSync(metaDir, { recursive: true })
  const writeJson = (rel, obj) => fs.writeFileSync(path.join(outdir, rel), JSON.stringify(obj, null, 2) + '\n')
  const info = {
    codebase_version: layout,
    robot_type: 'cmr_versius',
    total_episodes: args.episodes,
    total_frames: totalFrames,
    total_tasks: numTasks,
    ...(layout === 'v2.1' ? { total_videos: 0, total_chunks: Math.ceil(args.episodes / args.chunksSize) } : {}),
    chunks_size: args.chunksSize,
    ...(layout === 'v3.0' ? { data_files_size_in_mb: 100, video_files_size_in_mb: 200 } : {}),
    fps,
    splits: { train: `0:${args.episodes}` },
    data_path: layout === 'v2.1'
      ? 'data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet'
      : 'data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet',
    video_path: null,
    features,
  }
  writeJson('meta/info.json', info)
  const slice = (start, end, original_key) => ({ start, end, original_key })
  const handSlices = (side, o) => ({
    [`${side}_position`]: slice(o + 0, o + 3, 'action'),
    [`${side}_orientation`]: { ...slice(o + 3, o + 7, 'action'), rotation_type: 'quaternion' },
    [`${side}_clutch_button`]: slice(o + 7, o + 8, 'action'),
    [`${side}_energy_button`]: slice(o + 8, o + 9, 'action'),
    [`${side}_thumbstick_button`]: slice(o + 9, o + 10, 'action'),
    [`${side}_gripper`]: slice(o + 10, o + 11, 'action'),
    [`${side}_thumbstick`]: slice(o + 11, o + 13, 'action'),
  })
  const st = 'observation.state'
  writeJson('meta/modality.json', {
    state: {
      arm_engageable: slice(0, 2, st), arm_color: slice(2, 7, st), arm_instrument_type: slice(7, 12, st),
      translation_scaling: slice(12, 13, st), rotation_scaling: slice(13, 14, st),
      electrosurgery_mode: slice(14, 16, st), haptic_engaged: slice(16, 18, st), icg: slice(18, 20, st),
      arm_linked_to_haptic: slice(20, 22, st), instrument_type: slice(22, 24, st),
    },
    action: { ...handSlices('left', 0), ...handSlices('right', 13) },
    video: { endoscope: { original_key: 'observation.images.endoscope' } },
    annotation: { 'human.task_description': { original_key: 'task_index' } },
  })
  fs.writeFileSync(path.join(metaDir, 'README.md'),
    `Synthetic CMR Versius-shaped LeRobot ${layout} dataset written by OpenMaster tests/dataset/js/write_dataset.mjs (seed ${args.seed}). Not real data.\n`)

  if (layout === 'v2.1') {
    fs.writeFileSync(path.join(metaDir, 'tasks.jsonl'), tasks.map((task, i) => JSON.stringify({ task_index: i, task })).join('\n') + '\n')
    fs.writeFileSync(path.join(metaDir, 'episodes.jsonl'), episodes.map((ep, e) =>
      JSON.stringify({ episode_index: e, tasks: [tasks[ep.task_index[0]]], length: ep.length })).join('\n') + '\n')
    fs.writeFileSync(path.join(metaDir, 'episodes_stats.jsonl'), episodes.map((ep, e) =>
      JSON.stringify({ episode_index: e, stats: featureStats(ep, ep.length) })).join('\n') + '\n')
  } else {
    writeJson('meta/stats.json', featureStats(concatEpisodes(episodes), totalFrames))
    // tasks.parquet: pandas DataFrame indexed by task string (index written as column "task")
    const tasksTable = new arrow.Table({
      task_index: arrow.makeVector(BigInt64Array.from(tasks.map((_, i) => BigInt(i)))),
      task: arrow.vectorFromArray(tasks, new arrow.Utf8()),
    })
    const tb = writeMetaFile(tasksTable, { pandas: TASKS_PANDAS_METADATA })
    fs.writeFileSync(path.join(metaDir, 'tasks.parquet'), tb)
    expected.files['meta/tasks.parquet'] = {
      kind: 'meta', num_rows: tasks.length, num_row_groups: 1, row_group_rows: [tasks.length],
      columns: { task_index: tasks.map((_, i) => i), task: tasks },
    }
    // meta/episodes/chunk-000/file-000.parquet: one row per episode
    const epStats = episodeMeta.map(m => featureStats(episodes[m.episode_index], m.length))
    const I64 = (xs) => arrow.makeVector(BigInt64Array.from(xs, BigInt))
    const cols = {
      episode_index: episodeMeta.map(m => m.episode_index),
      tasks: episodeMeta.map(m => [m.task]),
      length: episodeMeta.map(m => m.length),
      'data/chunk_index': episodeMeta.map(m => m.chunk),
      'data/file_index': episodeMeta.map(m => m.file),
      dataset_from_index: episodeMeta.map(m => m.from),
      dataset_to_index: episodeMeta.map(m => m.to),
      'meta/episodes/chunk_index': episodeMeta.map(() => 0),
      'meta/episodes/file_index': episodeMeta.map(() => 0),
    }
    const vectors = {}
    for (const [k, v] of Object.entries(cols)) {
      vectors[k] = k === 'tasks' ? arrow.vectorFromArray(v, new arrow.List(new arrow.Field('element', new arrow.Utf8(), true))) : I64(v)
    }
    const statCols = {}
    for (const feat of Object.keys(features)) {
      for (const stat of ['min', 'max', 'mean', 'std', 'count']) {
        const name = `stats/${feat}/${stat}`
        statCols[name] = epStats.map(s => s[feat][stat])
        vectors[name] = stat === 'count'
          ? arrow.vectorFromArray(statCols[name].map(a => a.map(BigInt)), new arrow.List(new arrow.Field('element', new arrow.Int64(), true)))
          : arrow.vectorFromArray(statCols[name], new arrow.List(new arrow.Field('element', new arrow.Float64(), true)))
      }
    }
    const eb = writeMetaFile(new arrow.Table(vectors))
    const erel = 'meta/episodes/chunk-000/file-000.parquet'
    fs.mkdirSync(path.dirname(path.join(outdir, erel)), { recursive: true })
    fs.writeFileSync(path.join(outdir, erel), eb)
    expected.files[erel] = {
      kind: 'meta', num_rows: episodeMeta.length, num_row_groups: 1, row_group_rows: [episodeMeta.length],
      columns: { ...cols, ...statCols },
    }
  }

  fs.writeFileSync(path.join(outdir, 'expected.json'), JSON.stringify(toJsonSafe(expected)) + '\n')
  process.stdout.write(JSON.stringify(summary) + '\n')
}

// run only when executed directly (write_malformed.mjs imports the writer functions)
if (process.argv[1] && import.meta.url === pathToFileURL(path.resolve(process.argv[1])).href) {
  try { main() } catch (e) { process.stderr.write(`write_dataset: ${e.stack || e}\n`); process.exit(1) }
}
