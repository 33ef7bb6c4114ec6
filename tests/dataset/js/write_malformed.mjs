#!/usr/bin/env node
// write_malformed.mjs: write one small valid Versius-shaped Parquet file (parquet-wasm, snappy,
// data page v1, dictionary, 2 row groups) and broken copies of it made by byte surgery, for the
// error paths of a Parquet reader. OUTDIR/malformed.json describes every file:
//   {"files": {"<name>": {"expect": "ok"|"error", "what": "...", "detail": {...},
//                         "hyparquet": "ok" | "error: <message>",
//                         "read_parquet": "ok" | "error (exit 1): <message>"}},
//    "valid_expected": {num_rows, num_row_groups, columns: {...}}}
// "hyparquet" records what plain hyparquet (+ hyparquet-compressors) did with the file,
// "read_parquet" what read_parquet.mjs (hyparquet plus footer cross-checks) did. A C++ reader
// should reject every "expect": "error" file with a clear error, even where plain hyparquet
// happens to read it (it does not cross-check every footer field).
//
// Usage: node write_malformed.mjs OUTDIR [--seed S]

import fs from 'node:fs'
import path from 'node:path'
import { spawnSync } from 'node:child_process'
import { fileURLToPath } from 'node:url'
import { parquetReadObjects } from 'hyparquet'
import { compressors } from 'hyparquet-compressors'
import { genEpisode, writeDataFile, rowsOf, VARIANTS, INT_COLS } from './write_dataset.mjs'
import {
  mulberry32, parseCompactStruct, field, patchZigzagInPlace, footerRange, PTYPE, toArrayBuffer, toJsonSafe,
} from './lib/common.mjs'

const argv = process.argv.slice(2)
let outdir, seed = 7
for (let i = 0; i < argv.length; i++) {
  if (argv[i] === '--seed') seed = Number(argv[++i])
  else if (!argv[i].startsWith('--') && !outdir) outdir = argv[i]
  else { process.stderr.write(`write_malformed: bad argument ${argv[i]}\n`); process.exit(2) }
}
if (!outdir) { process.stderr.write('usage: write_malformed.mjs OUTDIR [--seed S]\n'); process.exit(2) }
fs.mkdirSync(outdir, { recursive: true })

// ----------------------------------------------------------------------------- the valid file
const N = 8, RG = 4
const ep = genEpisode(mulberry32(seed), { episodeIndex: 0, length: N, fps: 30, globalStart: 0, taskIndex: 0 })
const valid = writeDataFile(ep, VARIANTS.A, RG, { note: 'OpenMaster write_malformed.mjs valid base file' })
const files = {}

// footer helpers
function footer(b) {
  const { start, len } = footerRange(b)
  return { start, len, fmd: parseCompactStruct(b, start) }
}
function schemaElement(fmd, name) {
  return field(fmd.fields, 2).elems.find(e => Buffer.from(field(e.fields, 4).value).toString() === name)
}
function columnMeta(fmd, rg, leafPath0) {
  const ccs = field(field(fmd.fields, 4).elems[rg].fields, 1).elems
  for (const cc of ccs) {
    const md = field(cc.fields, 3).fields
    const p = field(md, 3).elems.map(e => Buffer.from(e.value).toString())
    if (p[0] === leafPath0) return md
  }
  throw new Error(`no column ${leafPath0}`)
}
function firstPage(b, md) {
  const off = Number((field(md, 11) ?? field(md, 9)).value)
  const ph = parseCompactStruct(b, off)
  return { off, ph }
}
function firstDataPage(b, md) {
  let p = Number((field(md, 11) ?? field(md, 9)).value)
  for (;;) {
    const ph = parseCompactStruct(b, p)
    if (Number(field(ph.fields, 1).value) !== 2) return { off: p, ph }
    p = ph.end + Number(field(ph.fields, 3).value)
  }
}

function add(name, bytes, expect, what, detail = {}) {
  files[name] = { expect, what, detail, bytes }
}

add('valid.parquet', valid, 'ok', `valid file: ${N} rows, ${N / RG} row groups, snappy, data page v1, dictionary, columns action/observation.state list<float32>[100], timestamp float32, ${INT_COLS.join('/')} int64`)

{ // truncated in the middle of the footer: no trailing length/magic
  const { start, len } = footerRange(valid)
  const cut = start + Math.floor(len / 2)
  add('truncated_tail.parquet', valid.slice(0, cut), 'error',
    'file cut in the middle of the footer: the last 4 bytes are not PAR1 and there is no footer length',
    { original_size: valid.length, truncated_size: cut })
}
{ // footer thrift cut in half, but a consistent length + PAR1 appended
  const { start, len } = footerRange(valid)
  const half = Math.floor(len / 2)
  const b = new Uint8Array(start + half + 8)
  b.set(valid.subarray(0, start + half))
  new DataView(b.buffer).setUint32(start + half, half, true)
  b.set([0x50, 0x41, 0x52, 0x31], start + half + 4)
  add('truncated_footer.parquet', b, 'error',
    'footer FileMetaData truncated to half its length; the footer length field and trailing PAR1 are consistent with the truncated footer, so the Thrift decoder runs off the end of the footer',
    { original_footer_len: len, footer_len: half })
}
{ // footer length larger than the file
  const b = valid.slice()
  new DataView(b.buffer).setUint32(b.length - 8, b.length + 100, true)
  add('footer_length_too_large.parquet', b, 'error', 'footer length field (last 8..4 bytes) is larger than the file',
    { footer_len: b.length + 100, file_size: b.length })
}
{
  const b = valid.slice(); b.set([0x50, 0x41, 0x52, 0x30], 0)
  add('bad_leading_magic.parquet', b, 'error', 'leading magic is "PAR0" instead of "PAR1"')
}
{
  const b = valid.slice(); b.set([0x50, 0x41, 0x52, 0x45], b.length - 4)
  add('bad_trailing_magic.parquet', b, 'error', 'trailing magic is "PARE" instead of "PAR1" (e.g. an encrypted-footer file)')
}
{ // page header overwritten with 0xFF bytes
  const b = valid.slice()
  const { fmd } = footer(b)
  const md = columnMeta(fmd, 0, 'timestamp')
  const { off } = firstPage(b, md)
  b.fill(0xff, off, off + 8)
  add('corrupt_page_header_garbage.parquet', b, 'error',
    'the first page header of column "timestamp" in row group 0 is overwritten with 8 bytes 0xFF (Thrift field header with invalid type 15); the footer is intact',
    { column: 'timestamp', row_group: 0, page_offset: off })
}
{ // negative compressed_page_size
  const b = valid.slice()
  const { fmd } = footer(b)
  const md = columnMeta(fmd, 0, 'frame_index')
  const { off, ph } = firstDataPage(b, md)
  const f = field(ph.fields, 3)
  const n = f.vend - f.vstart
  const neg = -(2n ** BigInt(7 * n - 1)) // most negative value that fits in the same varint length
  patchZigzagInPlace(b, f, neg)
  add('corrupt_page_header_negative_size.parquet', b, 'error',
    'the first data page header of column "frame_index" in row group 0 has a negative compressed_page_size',
    { column: 'frame_index', row_group: 0, page_offset: off, compressed_page_size: Number(neg), original: Number(f.value) })
}
{ // page size larger than the column chunk and the file
  const b = valid.slice()
  const { fmd } = footer(b)
  const md = columnMeta(fmd, 1, 'action')
  const { off, ph } = firstDataPage(b, md)
  const f = field(ph.fields, 3)
  const n = f.vend - f.vstart
  const big = 2n ** BigInt(7 * n - 1) - 1n
  if (Number(big) + off <= b.length) throw new Error('size_too_large: varint too short to point past the file')
  patchZigzagInPlace(b, f, big)
  add('corrupt_page_header_size_too_large.parquet', b, 'error',
    'the first data page header of column "action" in row group 1 has a compressed_page_size that runs past the column chunk and the end of the file',
    { column: 'action', row_group: 1, page_offset: off, compressed_page_size: Number(big), original: Number(f.value), file_size: b.length })
}
{ // invalid page type
  const b = valid.slice()
  const { fmd } = footer(b)
  const md = columnMeta(fmd, 0, 'episode_index')
  const { off, ph } = firstDataPage(b, md)
  patchZigzagInPlace(b, field(ph.fields, 1), 7)
  add('corrupt_page_header_bad_type.parquet', b, 'error',
    'the first data page of column "episode_index" in row group 0 has PageHeader.type = 7 (no such PageType)',
    { column: 'episode_index', row_group: 0, page_offset: off })
}
{ // ColumnMetaData.type disagrees with the schema (same width)
  const b = valid.slice()
  const { fmd } = footer(b)
  const details = []
  for (let rg = 0; rg < N / RG; rg++) {
    const md = columnMeta(fmd, rg, 'frame_index')
    patchZigzagInPlace(b, field(md, 1), PTYPE.DOUBLE)
    details.push(rg)
  }
  add('type_mismatch_column_meta.parquet', b, 'error',
    'ColumnMetaData.type of column "frame_index" says DOUBLE in every row group while its SchemaElement says INT64 (same 8-byte width, so only a cross-check catches it)',
    { column: 'frame_index', schema_type: 'INT64', column_meta_type: 'DOUBLE', row_groups: details })
}
{ // SchemaElement.type disagrees with the column chunks (different width)
  const b = valid.slice()
  const { fmd } = footer(b)
  const se = schemaElement(fmd, 'timestamp')
  patchZigzagInPlace(b, field(se.fields, 1), PTYPE.DOUBLE)
  add('type_mismatch_schema.parquet', b, 'error',
    'SchemaElement.type of "timestamp" says DOUBLE while its column chunks (ColumnMetaData.type) and pages hold FLOAT (4-byte) values',
    { column: 'timestamp', schema_type: 'DOUBLE', column_meta_type: 'FLOAT' })
}
{ // unsupported codec
  const b = valid.slice()
  const { fmd } = footer(b)
  const md = columnMeta(fmd, 0, 'index')
  patchZigzagInPlace(b, field(md, 4), 3) // LZO
  add('unsupported_codec_lzo.parquet', b, 'error',
    'ColumnMetaData.codec of column "index" in row group 0 says LZO (3); the pages are really snappy',
    { column: 'index', row_group: 0, codec: 'LZO' })
}
{ // row group num_rows disagrees with the column chunks
  const b = valid.slice()
  const { fmd } = footer(b)
  const rg0 = field(fmd.fields, 4).elems[0]
  const f = field(rg0.fields, 3)
  patchZigzagInPlace(b, f, Number(f.value) + 1)
  add('row_group_num_rows_mismatch.parquet', b, 'error',
    `RowGroup[0].num_rows says ${Number(f.value) + 1} while its column chunks hold ${Number(f.value)} rows (FileMetaData.num_rows unchanged)`,
    { row_group: 0, num_rows: Number(f.value) + 1, actual_rows: Number(f.value) })
}

// ----------------------------------------------------------------------------- write + probe
const report = { tool: 'write_malformed.mjs', seed, files: {}, valid_expected: {
  num_rows: N, num_row_groups: N / RG,
  columns: {
    action: rowsOf(ep.action, N), 'observation.state': rowsOf(ep.state, N), timestamp: Array.from(ep.timestamp),
    ...Object.fromEntries(INT_COLS.map(c => [c, ep[c]])),
  },
} }
for (const [name, f] of Object.entries(files)) {
  fs.writeFileSync(path.join(outdir, name), f.bytes)
  let hy
  try {
    const rows = await parquetReadObjects({ file: toArrayBuffer(f.bytes), compressors })
    hy = `ok (${rows.length} rows)`
  } catch (e) { hy = `error: ${e && e.message ? e.message : e}` }
  const rp = spawnSync(process.execPath, [fileURLToPath(new URL('./read_parquet.mjs', import.meta.url)), path.join(outdir, name), '--no-pages'], { encoding: 'utf8' })
  const rpr = rp.status === 0 ? 'ok' : `error (exit ${rp.status}): ${rp.stderr.trim().replace(/^read_parquet: [^:]*: /, '')}`
  report.files[name] = { expect: f.expect, what: f.what, detail: f.detail, size: f.bytes.length, hyparquet: hy, read_parquet: rpr }
}
fs.writeFileSync(path.join(outdir, 'malformed.json'), JSON.stringify(toJsonSafe(report), null, 1) + '\n')
process.stdout.write(JSON.stringify(Object.fromEntries(Object.entries(report.files).map(([k, v]) => [k, { expect: v.expect, hyparquet: v.hyparquet, read_parquet: v.read_parquet }]))) + '\n')
