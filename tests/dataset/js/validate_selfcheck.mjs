#!/usr/bin/env node
// validate_selfcheck.mjs: check validate_lerobot.mjs itself. It writes v2.1 and v3.0 datasets with
// write_dataset.mjs (must validate ok, and --dump-episode must give back expected.json's values),
// then corrupt copies, each of which must fail (exit 1) with the right error message and, where
// the corruption is local, with no other error.
//
// Usage: node validate_selfcheck.mjs [WORKDIR] [--keep]
// Prints one line per failed check and "validate_selfcheck: N passed, N failed"; exit 1 on failure.
//
// Corruptions: wrong length in episodes.jsonl; a stats mean changed (episodes_stats.jsonl,
// meta/stats.json, v3.0 episodes parquet); feature names of the wrong length; duplicate names; a
// timestamp off by 10 ms; a missing column; a float64 column where info.json says float32;
// frame_index out of order; episode missing from episodes.jsonl; dataset_from_index off by one;
// tasks.parquet without pandas metadata; splits wrong; an unreferenced data file; a required
// info.json key missing; a min off by one float32 ulp.

import fs from 'node:fs'
import os from 'node:os'
import path from 'node:path'
import { spawnSync } from 'node:child_process'
import { fileURLToPath } from 'node:url'
import { parquetMetadata, parquetReadObjects } from 'hyparquet'
import { compressors } from 'hyparquet-compressors'
import { parquetWriteBuffer } from 'hyparquet-writer'
import { toArrayBuffer } from './lib/common.mjs'

const here = path.dirname(fileURLToPath(import.meta.url))
const argv = process.argv.slice(2)
const keep = argv.includes('--keep')
const workArg = argv.find(a => !a.startsWith('--'))
const work = workArg ? path.resolve(workArg) : fs.mkdtempSync(path.join(os.tmpdir(), 'om-validate-selfcheck-'))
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
function validate(dir, extra = []) {
  const r = run('validate_lerobot.mjs', [dir, ...extra])
  let json = null
  try { json = JSON.parse(r.stdout) } catch { /* reported by the caller */ }
  return { status: r.status, json, stderr: r.stderr }
}
const copy = (src, dst) => { fs.rmSync(dst, { recursive: true, force: true }); fs.cpSync(src, dst, { recursive: true }) }
const readJson = (p) => JSON.parse(fs.readFileSync(p, 'utf8'))
const writeJson = (p, o) => fs.writeFileSync(p, JSON.stringify(o, null, 2) + '\n')
const readJsonl = (p) => fs.readFileSync(p, 'utf8').trim().split('\n').map(l => JSON.parse(l))
const writeJsonl = (p, xs) => fs.writeFileSync(p, xs.map(x => JSON.stringify(x)).join('\n') + '\n')

/**
 * Rewrite a Parquet file with hyparquet-writer, keeping its schema except for what edit() changes.
 * edit({schema, rows}) may change rows (objects as hyparquet reads them) and schema elements.
 */
async function rewriteParquet(file, edit) {
  const ab = toArrayBuffer(new Uint8Array(fs.readFileSync(file)))
  const md = parquetMetadata(ab)
  const rows = await parquetReadObjects({ file: ab, compressors })
  const schema = md.schema.map(e => {
    const s = { name: e.name }
    for (const k of ['type', 'repetition_type', 'converted_type', 'logical_type', 'num_children']) if (e[k] !== undefined) s[k] = e[k]
    return s
  })
  const kv = (md.key_value_metadata ?? []).map(x => ({ key: x.key, value: x.value }))
  const res = edit({ schema, rows, kv }) ?? {}
  const sch = res.schema ?? schema
  const names = []
  let k = 1
  const skip = (i) => { const n = sch[i].num_children ?? 0; let j = i + 1; for (let c = 0; c < n; c++) j = skip(j); return j }
  while (k < sch.length) { names.push(sch[k].name); k = skip(k) }
  sch[0].num_children = names.length
  const columnData = names.map(name => ({ name, data: rows.map(r => r[name]) }))
  const buf = parquetWriteBuffer({ columnData, schema: sch, codec: 'SNAPPY', kvMetadata: res.kv ?? kv })
  fs.writeFileSync(file, new Uint8Array(buf))
}
/** Remove top-level column `name` (and its children) from a flattened schema. */
function dropColumn(schema, name) {
  let k = 1
  const skip = (i) => { const n = schema[i].num_children ?? 0; let j = i + 1; for (let c = 0; c < n; c++) j = skip(j); return j }
  while (k < schema.length) {
    const end = skip(k)
    if (schema[k].name === name) return [...schema.slice(0, k), ...schema.slice(end)]
    k = end
  }
  throw new Error(`no column ${name}`)
}

/** Expect a failing validation whose errors match every regex in `want`; with `only`, nothing else. */
function expectErrors(label, dir, want, { only = null } = {}) {
  const v = validate(dir)
  if (!check(v.json !== null, `${label}: stdout is not one JSON object (exit ${v.status}, stderr ${v.stderr.trim()})`)) return
  check(v.status === 1 && v.json.ok === false, `${label}: expected exit 1 / ok false, got exit ${v.status} ok ${v.json.ok}`)
  for (const re of want) check(v.json.errors.some(e => re.test(e)), `${label}: no error matching ${re}; errors: ${JSON.stringify(v.json.errors.slice(0, 6))}`)
  if (only) {
    const other = v.json.errors.filter(e => !only.some(re => re.test(e)))
    check(other.length === 0, `${label}: unexpected other errors: ${JSON.stringify(other.slice(0, 6))}`)
  }
  check(v.json.error_count >= v.json.errors.filter(e => !/more errors of this kind/.test(e)).length, `${label}: error_count`)
}

try {
  // ------------------------------------------------------------------ valid datasets
  const base = {}
  for (const [name, args] of [
    ['v21', ['--layout', 'v2.1']],
    ['v30', ['--layout', 'v3.0']],
    ['v21odd', ['--layout', 'v2.1', '--episodes', '9', '--frames', '50', '--last-frames', '23', '--chunks-size', '4', '--fps', '60', '--tasks', '3']],
    ['v30odd', ['--layout', 'v3.0', '--episodes', '7', '--frames', '40', '--last-frames', '11', '--episodes-per-file', '3', '--chunks-size', '2', '--tasks', '3', '--variants', 'A,B,C,D,E,F,G,X']],
  ]) {
    const dir = path.join(work, name)
    fs.rmSync(dir, { recursive: true, force: true })
    const w = run('write_dataset.mjs', [dir, ...args])
    if (!check(w.status === 0, `write_dataset ${name}: exit ${w.status}: ${w.stderr.trim()}`)) continue
    base[name] = dir
    const v = validate(dir)
    const info = readJson(path.join(dir, 'meta/info.json'))
    if (check(v.json !== null, `${name}: stdout JSON`)) {
      check(v.status === 0 && v.json.ok === true && v.json.errors.length === 0, `${name}: valid dataset rejected: exit ${v.status} ${JSON.stringify(v.json.errors.slice(0, 5))}`)
      check(v.json.layout === info.codebase_version, `${name}: layout ${v.json.layout}`)
      check(v.json.episodes === info.total_episodes && v.json.frames === info.total_frames, `${name}: episodes/frames ${v.json.episodes}/${v.json.frames}`)
      check(v.json.checked.episodes === info.total_episodes && v.json.checked.rows === info.total_frames && v.json.checked.stats_values > 0, `${name}: checked ${JSON.stringify(v.json.checked)}`)
      check(JSON.stringify(v.json.features.action) === JSON.stringify({ dtype: 'float32', shape: [100] }), `${name}: features.action`)
    }
  }

  // ------------------------------------------------------------------ --dump-episode
  for (const name of ['v21', 'v30']) {
    if (!base[name]) continue
    const dir = base[name]
    const exp = readJson(path.join(dir, 'expected.json'))
    const E = 3
    const v = validate(dir, ['--dump-episode', String(E)])
    if (!check(v.json?.episode?.index === E, `${name}: --dump-episode ${E} missing`)) continue
    const [rel, f] = Object.entries(exp.files).find(([, x]) => x.kind === 'data' && x.episodes.includes(E))
    const rowsOf = f.columns.episode_index.map((e, i) => e === E ? i : -1).filter(i => i >= 0)
    check(v.json.episode.file === rel, `${name}: dump file ${v.json.episode.file} != ${rel}`)
    for (const [col, vals] of Object.entries(f.columns)) {
      const want = rowsOf.map(i => vals[i])
      check(JSON.stringify(v.json.episode.columns[col]) === JSON.stringify(want), `${name}: dumped column ${col} differs from expected.json`)
    }
    const bad = validate(dir, ['--dump-episode', '999'])
    check(bad.status === 1 && bad.json.errors.some(e => /--dump-episode 999: no such episode/.test(e)), `${name}: --dump-episode 999 not refused`)
  }

  // ------------------------------------------------------------------ corruptions (v2.1)
  if (base.v21) {
    const src = base.v21
    const c = (n) => { const d = path.join(work, `bad-${n}`); copy(src, d); return d }
    let d

    d = c('length')
    { const eps = readJsonl(path.join(d, 'meta/episodes.jsonl')); eps[2].length = 99; writeJsonl(path.join(d, 'meta/episodes.jsonl'), eps) }
    expectErrors('episodes.jsonl wrong length', d,
      [/data\/chunk-000\/episode_000002\.parquet: episode 2: file has 100 rows, meta\/episodes\.jsonl length 99/, /sum of episode lengths 699 != info\.json total_frames 700/],
      { only: [/length 99/, /sum of episode lengths 699/] })

    d = c('mean')
    let old
    { const st = readJsonl(path.join(d, 'meta/episodes_stats.jsonl')); old = st[1].stats.action.mean[3]; st[1].stats.action.mean[3] = old * 1.001; writeJsonl(path.join(d, 'meta/episodes_stats.jsonl'), st) }
    expectErrors('episodes_stats mean changed', d,
      [new RegExp(`meta/episodes_stats\\.jsonl: episode 1: feature 'action' dim 3 \\(quat_x_left\\): mean stored ${String(old * 1.001).replace(/[.+-]/g, '\\$&')} != recomputed ${String(old).replace(/[.+-]/g, '\\$&')}`)],
      { only: [/episode 1: feature 'action' dim 3 .*: mean/] })

    d = c('std')
    { const st = readJsonl(path.join(d, 'meta/episodes_stats.jsonl')); st[4].stats.action.std[13] *= 1.0001; writeJsonl(path.join(d, 'meta/episodes_stats.jsonl'), st) }
    expectErrors('episodes_stats std changed by 1e-4 rel', d, [/episode 4: feature 'action' dim 13 \(x_right\): std stored/], { only: [/dim 13 .*: std/] })

    d = c('min-ulp')
    { const st = readJsonl(path.join(d, 'meta/episodes_stats.jsonl')); const v = st[0].stats.action.min[0]; const f = new Float32Array([v]); const u = new Uint32Array(f.buffer); u[0] += 1; st[0].stats.action.min[0] = f[0]; writeJsonl(path.join(d, 'meta/episodes_stats.jsonl'), st) }
    expectErrors('episodes_stats min off by one float32 ulp', d, [/episode 0: feature 'action' dim 0 \(x_left\): min stored .* != recomputed/], { only: [/dim 0 \(x_left\): min/] })

    d = c('count')
    { const st = readJsonl(path.join(d, 'meta/episodes_stats.jsonl')); st[5].stats.timestamp.count = [101]; writeJsonl(path.join(d, 'meta/episodes_stats.jsonl'), st) }
    expectErrors('episodes_stats count wrong', d, [/episode 5: feature 'timestamp': count \[101\] != \[100\]/], { only: [/count \[101\]/] })

    d = c('names')
    { const info = readJson(path.join(d, 'meta/info.json')); info.features.action.names.pop(); writeJson(path.join(d, 'meta/info.json'), info) }
    expectErrors('feature names of the wrong length', d, [/meta\/info\.json: feature 'action': names has 99 entries, shape \[100\] needs 100/], { only: [/feature 'action': names has 99/] })

    d = c('dupnames')
    { const info = readJson(path.join(d, 'meta/info.json')); info.features['observation.state'].names[5] = info.features['observation.state'].names[4]; writeJson(path.join(d, 'meta/info.json'), info) }
    expectErrors('duplicate feature names', d, [/feature 'observation\.state': names has duplicate name "arm_2_color"/], { only: [/duplicate name/] })

    d = c('timestamp')
    await rewriteParquet(path.join(d, 'data/chunk-000/episode_000002.parquet'), ({ rows }) => { rows[17].timestamp = Math.fround(rows[17].timestamp + 0.01) })
    expectErrors('timestamp off by 10 ms', d,
      [/data\/chunk-000\/episode_000002\.parquet: episode 2 row 17: timestamp 0\.576666\d* differs from frame_index\/fps = 17\/30 = 0\.5666666\d* by 0\.01000 s \(> 0\.0001 s\)/],
      { only: [/episode 2 row 17: timestamp/, /episode 2: feature 'timestamp' dim 0: (mean|std)/] })

    d = c('missing')
    await rewriteParquet(path.join(d, 'data/chunk-000/episode_000004.parquet'), ({ schema }) => ({ schema: dropColumn(schema, 'task_index') }))
    expectErrors('missing column', d, [/data\/chunk-000\/episode_000004\.parquet: column 'task_index' \(feature int64 \[1\] in info\.json\) missing/], { only: [/column 'task_index' .* missing/] })

    d = c('float64')
    await rewriteParquet(path.join(d, 'data/chunk-000/episode_000001.parquet'), ({ schema }) => { schema.find(e => e.name === 'timestamp').type = 'DOUBLE' })
    expectErrors('float64 column where info says float32', d,
      [/data\/chunk-000\/episode_000001\.parquet: column 'timestamp' has Parquet physical type DOUBLE, info\.json dtype float32 needs FLOAT/], { only: [/physical type DOUBLE/] })

    d = c('list-float64')
    await rewriteParquet(path.join(d, 'data/chunk-000/episode_000003.parquet'), ({ schema }) => {
      const i = schema.findIndex(e => e.name === 'action'); schema[i + 2].type = 'DOUBLE'
    })
    expectErrors('list<double> where info says float32', d, [/episode_000003\.parquet: column 'action' has Parquet physical type DOUBLE, info\.json dtype float32 needs FLOAT/], { only: [/physical type DOUBLE/] })

    d = c('short-list')
    await rewriteParquet(path.join(d, 'data/chunk-000/episode_000006.parquet'), ({ rows }) => { rows[40]['observation.state'] = rows[40]['observation.state'].slice(0, 99) })
    expectErrors('a list row with 99 elements', d, [/episode_000006\.parquet: episode 6 row 40: 'observation\.state' has 99 elements, shape \[100\] needs 100/])

    d = c('frame-order')
    await rewriteParquet(path.join(d, 'data/chunk-000/episode_000005.parquet'), ({ rows }) => { const a = rows[10].frame_index; rows[10].frame_index = rows[11].frame_index; rows[11].frame_index = a })
    expectErrors('frame_index out of order', d, [/episode 5 row 10: frame_index 11, expected 10/, /episode 5 row 11: frame_index 10, expected 11/])

    d = c('task-index')
    await rewriteParquet(path.join(d, 'data/chunk-000/episode_000000.parquet'), ({ rows }) => { rows[3].task_index = 1n })
    expectErrors('task_index not the first task', d, [/episode_000000\.parquet: episode 0 row 3: task_index 1 != 0, the index of the episode's first task/])

    d = c('drop-episode')
    { const eps = readJsonl(path.join(d, 'meta/episodes.jsonl')); eps.splice(6, 1); writeJsonl(path.join(d, 'meta/episodes.jsonl'), eps) }
    expectErrors('episode missing from episodes.jsonl', d, [/meta\/episodes\.jsonl: 6 episodes, info\.json total_episodes 7/, /episode_000006\.parquet: data file not referenced by any episode/])

    d = c('splits')
    { const info = readJson(path.join(d, 'meta/info.json')); info.splits.train = '0:6'; writeJson(path.join(d, 'meta/info.json'), info) }
    expectErrors('splits wrong', d, [/splits\.train = "0:6", expected "0:7"/], { only: [/splits/] })

    d = c('nokey')
    { const info = readJson(path.join(d, 'meta/info.json')); delete info.total_chunks; writeJson(path.join(d, 'meta/info.json'), info) }
    expectErrors('info.json key missing', d, [/meta\/info\.json: required key 'total_chunks' missing \(v2\.1\)/], { only: [/total_chunks/] })

    d = c('dtype')
    { const info = readJson(path.join(d, 'meta/info.json')); info.features.index.dtype = 'int32'; writeJson(path.join(d, 'meta/info.json'), info) }
    expectErrors('default feature with another dtype', d, [/default feature 'index' is "int32" \[1\], expected int64 \[1\]/, /column 'index' has Parquet physical type INT64, info\.json dtype int32 needs INT32/])

    // positive case: a NaN in the data with NaN stats written the way Python's json does (bare NaN)
    d = c('nan')
    await rewriteParquet(path.join(d, 'data/chunk-000/episode_000002.parquet'), ({ rows }) => { rows[5].action[20] = NaN })
    {
      const p = path.join(d, 'meta/episodes_stats.jsonl')
      const st = readJsonl(p)
      for (const k of ['min', 'max', 'mean', 'std']) st[2].stats.action[k][20] = '@NaN@'
      fs.writeFileSync(p, st.map(x => JSON.stringify(x).replaceAll('"@NaN@"', 'NaN')).join('\n') + '\n')
      const v = validate(d, ['--dump-episode', '2'])
      check(v.status === 0 && v.json?.ok === true, `NaN in data + bare NaN stats: rejected ${JSON.stringify(v.json?.errors?.slice(0, 4))}`)
      check(v.json?.episode?.columns?.action?.[5]?.[20] === 'NaN', 'NaN in data: dumped as "NaN"')
      st[2].stats.action.mean[20] = 0.5
      fs.writeFileSync(p, st.map(x => JSON.stringify(x).replaceAll('"@NaN@"', 'NaN')).join('\n') + '\n')
      expectErrors('NaN in data, finite mean stored', d, [/episode 2: feature 'action' dim 20 \(clutchBtn_right\): mean stored 0\.5 != recomputed NaN/], { only: [/dim 20/] })
    }

    d = c('extra-file')
    fs.copyFileSync(path.join(d, 'data/chunk-000/episode_000000.parquet'), path.join(d, 'data/chunk-000/episode_000007.parquet'))
    expectErrors('unreferenced data file', d, [/episode_000007\.parquet: data file not referenced by any episode/, /data files hold 800 rows, info\.json total_frames 700/])
  }

  // ------------------------------------------------------------------ corruptions (v3.0)
  if (base.v30) {
    const src = base.v30
    const c = (n) => { const d = path.join(work, `bad30-${n}`); copy(src, d); return d }
    const epFile = 'meta/episodes/chunk-000/file-000.parquet'
    let d

    d = c('stats-json')
    { const st = readJson(path.join(d, 'meta/stats.json')); st.action.mean[7] += 0.5; writeJson(path.join(d, 'meta/stats.json'), st) }
    expectErrors('stats.json mean changed', d, [/meta\/stats\.json: feature 'action' dim 7 \(clutchBtn_left\): mean stored/], { only: [/meta\/stats\.json: feature 'action' dim 7/] })

    d = c('ep-mean')
    await rewriteParquet(path.join(d, epFile), ({ rows }) => { rows[2]['stats/observation.state/mean'][12] *= 1.01 })
    expectErrors('episodes parquet mean changed', d, [/meta\/episodes\/chunk-000\/file-000\.parquet: episode 2: feature 'observation\.state' dim 12 \(translationscaling\): mean stored/],
      { only: [/episode 2: feature 'observation\.state' dim 12/] })

    d = c('from-index')
    await rewriteParquet(path.join(d, epFile), ({ rows }) => { rows[3].dataset_from_index += 1n })
    expectErrors('dataset_from_index off by one', d, [/row 3: dataset_from_index 301, expected 300/, /dataset_to_index - dataset_from_index = 400 - 301 = 99 != length 100/])

    d = c('length')
    await rewriteParquet(path.join(d, epFile), ({ rows }) => { rows[5].length = 101n })
    expectErrors('episodes parquet wrong length', d, [/row 5: dataset_to_index - dataset_from_index = 600 - 500 = 100 != length 101/, /sum of episode lengths 1401 != info\.json total_frames 1400/])

    d = c('file-index')
    await rewriteParquet(path.join(d, epFile), ({ rows }) => { rows[4]['data/file_index'] = 1n })
    expectErrors('episode names the wrong data file', d, [/row 4: episode 4 rows \[400, 500\) are not inside data\/chunk-000\/file-001\.parquet/])

    d = c('pandas')
    await rewriteParquet(path.join(d, 'meta/tasks.parquet'), ({ kv }) => ({ kv: kv.filter(x => x.key !== 'pandas') }))
    expectErrors('tasks.parquet without pandas metadata', d, [/meta\/tasks\.parquet: key\/value metadata "pandas" missing "task" in index_columns/], { only: [/tasks\.parquet/] })

    d = c('task-dup')
    await rewriteParquet(path.join(d, 'meta/tasks.parquet'), ({ rows }) => { rows[1].task_index = 0n })
    expectErrors('duplicate task_index', d, [/meta\/tasks\.parquet row 1: duplicate task_index 0/])

    d = c('timestamp')
    await rewriteParquet(path.join(d, 'data/chunk-000/file-001.parquet'), ({ rows }) => { rows[150].timestamp = Math.fround(rows[150].timestamp - 0.01) })
    expectErrors('v3.0 timestamp off by 10 ms', d, [/data\/chunk-000\/file-001\.parquet: episode 3 row 50: timestamp .* differs from frame_index\/fps = 50\/30 .* by 0\.01000 s/],
      { only: [/episode 3 row 50: timestamp/, /episode 3: feature 'timestamp' dim 0/, /meta\/stats\.json: feature 'timestamp' dim 0/] })

    d = c('float64')
    await rewriteParquet(path.join(d, 'data/chunk-000/file-002.parquet'), ({ schema }) => { schema.find(e => e.name === 'timestamp').type = 'DOUBLE' })
    expectErrors('v3.0 float64 column where info says float32', d, [/data\/chunk-000\/file-002\.parquet: column 'timestamp' has Parquet physical type DOUBLE/], { only: [/physical type DOUBLE/] })

    d = c('missing')
    await rewriteParquet(path.join(d, 'data/chunk-000/file-000.parquet'), ({ schema }) => ({ schema: dropColumn(schema, 'observation.state') }))
    expectErrors('v3.0 missing column', d, [/data\/chunk-000\/file-000\.parquet: column 'observation\.state' \(feature float32 \[100\] in info\.json\) missing/],
      { only: [/column 'observation\.state' .* missing/] })

    d = c('nokey')
    { const info = readJson(path.join(d, 'meta/info.json')); delete info.data_files_size_in_mb; writeJson(path.join(d, 'meta/info.json'), info) }
    expectErrors('v3.0 info.json key missing', d, [/required key 'data_files_size_in_mb' missing \(v3\.0\)/], { only: [/data_files_size_in_mb/] })
  }

  // ------------------------------------------------------------------ usage / unreadable
  check(run('validate_lerobot.mjs', []).status === 2, 'usage: no DIR -> exit 2')
  check(run('validate_lerobot.mjs', [work, '--bogus']).status === 2, 'usage: unknown option -> exit 2')
  check(run('validate_lerobot.mjs', [work, '--dump-episode', 'x']).status === 2, 'usage: bad --dump-episode -> exit 2')
  {
    const v = validate(path.join(work, 'does-not-exist'))
    check(v.status === 1 && v.json?.ok === false && /not a directory/.test(v.json.errors[0]), 'missing DIR -> exit 1 with an error')
  }
} catch (e) {
  check(false, `validate_selfcheck crashed: ${e.stack || e}`)
}

if (!keep && !workArg) fs.rmSync(work, { recursive: true, force: true })
process.stdout.write(`validate_selfcheck: ${passed} passed, ${failed} failed\n`)
process.exit(failed ? 1 : 0)
