#!/usr/bin/env node
// selfcheck.mjs: check the JS tools against each other before the C++ tests trust them.
//
// Usage: node selfcheck.mjs [WORKDIR] [--keep]
//   WORKDIR  where datasets are written (default: a fresh temp dir, removed unless --keep)
//
// What it does:
//   1. writes a default v2.1 and a default v3.0 dataset, and an odd-shaped v2.1 one (several
//      chunks, short last episode, uneven row groups), with write_dataset.mjs;
//   2. for every Parquet file in each expected.json runs `node read_parquet.mjs FILE` (hyparquet
//      with footer cross-checks) and compares num_rows, row groups and every value with
//      expected.json (numbers compared exactly; float columns must be float32-exact);
//   3. reads every file a second time with parquet-wasm's reader (arrow-rs) and compares again;
//   4. checks the LeRobot metadata against the data (info.json totals, data_path templates,
//      episodes.jsonl / meta/episodes parquet ranges, tasks);
//   5. checks determinism (same arguments -> byte-identical files);
//   6. runs write_malformed.mjs and checks read_parquet.mjs accepts the valid file (values equal)
//      and rejects (non-zero exit) every broken one.
// Prints one line per failed check and a closing "N passed, N failed" line; exit 1 on failure.

import fs from 'node:fs'
import os from 'node:os'
import path from 'node:path'
import { spawnSync } from 'node:child_process'
import { fileURLToPath } from 'node:url'
import * as arrow from 'apache-arrow'
import * as pw from 'parquet-wasm/node'
import { toJsonSafe } from './lib/common.mjs'

const here = path.dirname(fileURLToPath(import.meta.url))
const argv = process.argv.slice(2)
const keep = argv.includes('--keep')
const workArg = argv.find(a => !a.startsWith('--'))
const work = workArg ? path.resolve(workArg) : fs.mkdtempSync(path.join(os.tmpdir(), 'om-pq-selfcheck-'))
fs.mkdirSync(work, { recursive: true })

let passed = 0, failed = 0
function check(ok, what) {
  if (ok) passed++
  else { failed++; process.stdout.write(`FAIL ${what}\n`) }
  return ok
}

function run(script, args) {
  const r = spawnSync(process.execPath, [path.join(here, script), ...args], { encoding: 'utf8', maxBuffer: 1 << 30 })
  return { status: r.status, stdout: r.stdout, stderr: r.stderr }
}

/** First difference between a and b (strict for numbers), or null. */
function diff(a, b, where = '') {
  if (typeof a === 'number' && typeof b === 'number') return Object.is(a, b) || a === b ? null : `${where}: ${a} != ${b}`
  if (Array.isArray(a) && Array.isArray(b)) {
    if (a.length !== b.length) return `${where}: length ${a.length} != ${b.length}`
    for (let i = 0; i < a.length; i++) { const d = diff(a[i], b[i], `${where}[${i}]`); if (d) return d }
    return null
  }
  if (a && b && typeof a === 'object' && typeof b === 'object') {
    const ka = Object.keys(a).sort(), kb = Object.keys(b).sort()
    if (ka.join('\u0000') !== kb.join('\u0000')) return `${where}: keys ${ka} != ${kb}`
    for (const k of ka) { const d = diff(a[k], b[k], `${where}.${k}`); if (d) return d }
    return null
  }
  return a === b ? null : `${where}: ${JSON.stringify(a)} != ${JSON.stringify(b)}`
}

function isFloat32Exact(v) {
  if (Array.isArray(v)) return v.every(isFloat32Exact)
  return typeof v !== 'number' || Math.fround(v) === v
}

/** Read with parquet-wasm (arrow-rs reader) into {column: [values]}. */
function readWithArrowRs(file) {
  const bytes = new Uint8Array(fs.readFileSync(file))
  const t = arrow.tableFromIPC(pw.readParquet(bytes).intoIPCStream())
  const conv = (v) => {
    if (v === null || v === undefined) return null
    if (typeof v === 'bigint') return toJsonSafe(v)
    if (typeof v === 'object' && typeof v.toArray === 'function') return Array.from(v.toArray(), conv)
    return toJsonSafe(v)
  }
  const out = {}
  for (const f of t.schema.fields) {
    const col = t.getChild(f.name)
    out[f.name] = Array.from({ length: t.numRows }, (_, i) => conv(col.get(i)))
  }
  return { num_rows: t.numRows, columns: out }
}

function checkDataset(dir, label) {
  const expected = JSON.parse(fs.readFileSync(path.join(dir, 'expected.json'), 'utf8'))
  const info = JSON.parse(fs.readFileSync(path.join(dir, 'meta/info.json'), 'utf8'))
  const readBack = {}
  for (const [rel, exp] of Object.entries(expected.files)) {
    const file = path.join(dir, rel)
    const r = run('read_parquet.mjs', [file])
    if (!check(r.status === 0, `${label} ${rel}: read_parquet exit ${r.status}: ${r.stderr.trim()}`)) continue
    const got = JSON.parse(r.stdout)
    readBack[rel] = got
    check(got.num_rows === exp.num_rows, `${label} ${rel}: num_rows ${got.num_rows} != ${exp.num_rows}`)
    check(got.row_groups.length === exp.num_row_groups, `${label} ${rel}: row groups ${got.row_groups.length} != ${exp.num_row_groups}`)
    check(!diff(got.row_groups.map(g => g.num_rows), exp.row_group_rows), `${label} ${rel}: row group sizes ${got.row_groups.map(g => g.num_rows)}`)
    const d = diff(got.columns, exp.columns, 'columns')
    check(!d, `${label} ${rel} (hyparquet): ${d}`)
    if (exp.kind === 'data') {
      for (const c of ['action', 'observation.state', 'timestamp']) {
        check(isFloat32Exact(exp.columns[c]), `${label} ${rel}: expected ${c} not float32-exact`)
      }
      check(exp.columns.action.every(r => r.length === 100 && r.slice(26).every(v => v === 0)), `${label} ${rel}: action padding`)
    }
    let a
    try { a = readWithArrowRs(file) } catch (e) { check(false, `${label} ${rel}: parquet-wasm read: ${e.message}`); continue }
    check(a.num_rows === exp.num_rows, `${label} ${rel}: arrow-rs num_rows ${a.num_rows}`)
    const d2 = diff(a.columns, exp.columns, 'columns')
    check(!d2, `${label} ${rel} (arrow-rs): ${d2}`)
  }

  // metadata against data
  const dataFiles = Object.entries(expected.files).filter(([, e]) => e.kind === 'data')
  const total = dataFiles.reduce((s, [, e]) => s + e.num_rows, 0)
  check(info.total_frames === total, `${label}: info.total_frames ${info.total_frames} != ${total}`)
  check(info.codebase_version === expected.layout, `${label}: codebase_version`)
  for (const k of ['action', 'observation.state']) {
    check(info.features[k].shape[0] === 100 && info.features[k].names.length === 100 && info.features[k].dtype === 'float32', `${label}: features.${k}`)
  }
  const modality = JSON.parse(fs.readFileSync(path.join(dir, 'meta/modality.json'), 'utf8'))
  check(modality.action.left_position.start === 0 && modality.action.right_gripper.start === 23 &&
    modality.state.haptic_engaged.start === 16, `${label}: modality.json slices`)
  const fill = (tpl, vars) => tpl.replace(/\{(\w+):0(\d)d\}/g, (_, k, w) => String(vars[k]).padStart(Number(w), '0'))
  // all data rows, by global index
  const byIndex = new Map()
  for (const [rel, e] of dataFiles) e.columns.index.forEach((g, i) => byIndex.set(g, { rel, i, e }))
  check(byIndex.size === total, `${label}: global index unique`)
  if (expected.layout === 'v2.1') {
    const eps = fs.readFileSync(path.join(dir, 'meta/episodes.jsonl'), 'utf8').trim().split('\n').map(l => JSON.parse(l))
    const tasks = fs.readFileSync(path.join(dir, 'meta/tasks.jsonl'), 'utf8').trim().split('\n').map(l => JSON.parse(l))
    check(eps.length === info.total_episodes, `${label}: episodes.jsonl count`)
    check(tasks.length === info.total_tasks, `${label}: tasks.jsonl count`)
    const stats = fs.readFileSync(path.join(dir, 'meta/episodes_stats.jsonl'), 'utf8').trim().split('\n').map(l => JSON.parse(l))
    check(stats.length === eps.length, `${label}: episodes_stats.jsonl count`)
    for (const ep of eps) {
      const rel = fill(info.data_path, { episode_chunk: Math.floor(ep.episode_index / info.chunks_size), episode_index: ep.episode_index })
      const e = expected.files[rel]
      if (!check(!!e, `${label}: data_path ${rel} missing`)) continue
      check(e.num_rows === ep.length, `${label}: ${rel} length`)
      check(e.columns.episode_index.every(v => v === ep.episode_index), `${label}: ${rel} episode_index`)
      check(e.columns.frame_index.every((v, i) => v === i), `${label}: ${rel} frame_index`)
      const ti = e.columns.task_index[0]
      check(ep.tasks[0] === tasks.find(t => t.task_index === ti)?.task, `${label}: ${rel} task`)
      const st = stats.find(s => s.episode_index === ep.episode_index).stats
      check(st.timestamp.max[0] === Math.max(...e.columns.timestamp) && st.action.count[0] === ep.length, `${label}: ${rel} stats`)
    }
  } else {
    const epRel = 'meta/episodes/chunk-000/file-000.parquet'
    const epCols = readBack[epRel]?.columns
    const taskCols = readBack['meta/tasks.parquet']?.columns
    if (check(!!epCols && !!taskCols, `${label}: meta parquet read`)) {
      check(epCols.episode_index.length === info.total_episodes, `${label}: episodes parquet rows`)
      epCols.episode_index.forEach((epi, k) => {
        const from = epCols.dataset_from_index[k], to = epCols.dataset_to_index[k]
        const rel = fill(info.data_path, { chunk_index: epCols['data/chunk_index'][k], file_index: epCols['data/file_index'][k] })
        const e = expected.files[rel]
        if (!check(!!e, `${label}: episode ${epi} -> ${rel} missing`)) return
        check(to - from === epCols.length[k], `${label}: episode ${epi} range length`)
        let ok = true
        for (let g = from; g < to; g++) {
          const at = byIndex.get(g)
          if (!at || at.rel !== rel || at.e.columns.episode_index[at.i] !== epi || at.e.columns.frame_index[at.i] !== g - from) { ok = false; break }
          const ti = at.e.columns.task_index[at.i]
          if (taskCols.task[taskCols.task_index.indexOf(ti)] !== epCols.tasks[k][0]) { ok = false; break }
        }
        check(ok, `${label}: episode ${epi} rows ${from}..${to} in ${rel}`)
      })
    }
  }
}

try {
  const sets = [
    ['v21', ['--layout', 'v2.1']],
    ['v30', ['--layout', 'v3.0']],
    ['v21odd', ['--layout', 'v2.1', '--episodes', '9', '--frames', '50', '--last-frames', '23', '--chunks-size', '4',
      '--row-group-rows', '16', '--seed', '5', '--fps', '60', '--tasks', '3']],
    ['v30odd', ['--layout', 'v3.0', '--episodes', '7', '--frames', '40', '--last-frames', '11', '--episodes-per-file', '3',
      '--row-group-rows', '25', '--seed', '9', '--variants', 'G,C,X']],
  ]
  for (const [name, args] of sets) {
    const dir = path.join(work, name)
    fs.rmSync(dir, { recursive: true, force: true })
    const r = run('write_dataset.mjs', [dir, ...args])
    if (!check(r.status === 0, `write_dataset ${name}: exit ${r.status}: ${r.stderr.trim()}`)) continue
    let summary
    try { summary = JSON.parse(r.stdout) } catch { summary = null }
    check(summary && r.stdout.trim().split('\n').length === 1, `write_dataset ${name}: one-line JSON summary`)
    checkDataset(dir, name)
  }
  // coverage of the default v2.1 dataset
  {
    const exp = JSON.parse(fs.readFileSync(path.join(work, 'v21/expected.json'), 'utf8'))
    const all = { codecs: new Set(), pages: new Set(), enc: new Set() }
    for (const rel of Object.keys(exp.files)) {
      const info = JSON.parse(run('read_parquet.mjs', [path.join(work, 'v21', rel), '--no-values']).stdout)
      check(info.row_groups.length >= 3, `v21 ${rel}: >= 3 row groups`)
      for (const rg of info.row_groups) for (const c of rg.columns) {
        all.codecs.add(c.codec)
        for (const p of c.pages) { all.pages.add(p.type); all.enc.add(p.encoding) }
      }
    }
    for (const c of ['SNAPPY', 'ZSTD', 'UNCOMPRESSED', 'GZIP']) check(all.codecs.has(c), `v21 coverage: codec ${c}`)
    for (const p of ['DATA_PAGE', 'DATA_PAGE_V2', 'DICTIONARY_PAGE']) check(all.pages.has(p), `v21 coverage: page ${p}`)
    for (const e of ['PLAIN', 'RLE_DICTIONARY', 'PLAIN_DICTIONARY']) check(all.enc.has(e), `v21 coverage: encoding ${e}`)
    check(!all.enc.has('DELTA_BINARY_PACKED'), 'v21 coverage: no DELTA encodings by default')
  }
  // determinism
  {
    const d2 = path.join(work, 'v21again')
    fs.rmSync(d2, { recursive: true, force: true })
    run('write_dataset.mjs', [d2, '--layout', 'v2.1'])
    const exp = JSON.parse(fs.readFileSync(path.join(work, 'v21/expected.json'), 'utf8'))
    for (const rel of [...Object.keys(exp.files), 'expected.json', 'meta/info.json']) {
      check(Buffer.compare(fs.readFileSync(path.join(work, 'v21', rel)), fs.readFileSync(path.join(d2, rel))) === 0, `determinism: ${rel}`)
    }
  }
  // malformed files
  {
    const dir = path.join(work, 'malformed')
    fs.rmSync(dir, { recursive: true, force: true })
    const r = run('write_malformed.mjs', [dir])
    if (check(r.status === 0, `write_malformed: exit ${r.status}: ${r.stderr.trim()}`)) {
      const m = JSON.parse(fs.readFileSync(path.join(dir, 'malformed.json'), 'utf8'))
      for (const [name, f] of Object.entries(m.files)) {
        const rr = run('read_parquet.mjs', [path.join(dir, name)])
        if (f.expect === 'ok') {
          if (check(rr.status === 0, `malformed ${name}: valid file rejected: ${rr.stderr.trim()}`)) {
            const got = JSON.parse(rr.stdout)
            const d = diff(got.columns, m.valid_expected.columns, 'columns')
            check(!d && got.row_groups.length === m.valid_expected.num_row_groups, `malformed ${name}: ${d}`)
          }
        } else {
          check(rr.status === 1 && rr.stderr.trim().length > 0, `malformed ${name}: expected exit 1 with a message, got ${rr.status}`)
        }
      }
    }
  }
  // read_parquet usage / unreadable file
  check(run('read_parquet.mjs', []).status === 2, 'read_parquet: usage exit 2')
  check(run('read_parquet.mjs', [path.join(work, 'does-not-exist.parquet')]).status === 1, 'read_parquet: missing file exit 1')
} catch (e) {
  check(false, `selfcheck crashed: ${e.stack || e}`)
}

if (!keep && !workArg) fs.rmSync(work, { recursive: true, force: true })
process.stdout.write(`selfcheck: ${passed} passed, ${failed} failed\n`)
process.exit(failed ? 1 : 0)
