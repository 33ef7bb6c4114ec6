// Shared helpers for the OpenMaster Parquet test tools (plain ESM, node only, no network).
//
//   - mulberry32(seed)             deterministic PRNG returning floats in [0,1)
//   - toJsonSafe(value)            BigInt -> Number (or string when |v| > 2^53), NaN/±Inf/-0 -> strings,
//                                  typed arrays -> arrays, Uint8Array -> {"hex": "..."}
//   - inspectFile(bytes)           footer + page-by-page summary of a Parquet file, read with
//                                  hyparquet's own metadata / page-header decoders
//   - thrift compact walker        parseCompactStruct(bytes, offset) -> field tree with byte offsets,
//                                  used for in-place byte surgery (same-length varint patches)

import { parquetMetadata } from 'hyparquet'
import { parquetHeader } from 'hyparquet/src/column.js'

/** Deterministic PRNG (mulberry32). Returns a function producing floats in [0,1). */
export function mulberry32(seed) {
  let a = (seed >>> 0) || 0x9e3779b9
  return function () {
    a = (a + 0x6d2b79f5) >>> 0
    let t = a
    t = Math.imul(t ^ (t >>> 15), t | 1)
    t ^= t + Math.imul(t ^ (t >>> 7), t | 61)
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296
  }
}

const MAX_SAFE = BigInt(Number.MAX_SAFE_INTEGER)

/** Convert a decoded value into something JSON.stringify can write losslessly. */
export function toJsonSafe(v) {
  if (typeof v === 'bigint') {
    if (v <= MAX_SAFE && v >= -MAX_SAFE) return Number(v)
    return v.toString()
  }
  if (typeof v === 'number') {
    if (Number.isNaN(v)) return 'NaN'
    if (v === Infinity) return 'Infinity'
    if (v === -Infinity) return '-Infinity'
    if (Object.is(v, -0)) return '-0'
    return v
  }
  if (v === null || v === undefined) return null
  if (v instanceof Uint8Array) return { hex: Buffer.from(v).toString('hex') }
  if (ArrayBuffer.isView(v)) return Array.from(v, toJsonSafe)
  if (Array.isArray(v)) return v.map(toJsonSafe)
  if (v instanceof Date) return v.toISOString()
  if (typeof v === 'object') {
    const o = {}
    for (const [k, x] of Object.entries(v)) {
      if (x === undefined) continue
      o[k] = toJsonSafe(x)
    }
    return o
  }
  return v
}

/** Uint8Array/Buffer -> ArrayBuffer holding exactly those bytes. */
export function toArrayBuffer(bytes) {
  return bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength)
}

/**
 * Walk the pages of one column chunk with hyparquet's page-header decoder.
 * Returns [{type, offset, header_size, compressed_page_size, uncompressed_page_size, ...}].
 */
export function walkPages(bytes, meta) {
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength)
  const start = Number(meta.dictionary_page_offset ?? meta.data_page_offset)
  const dpo = Number(meta.data_page_offset)
  const begin = meta.dictionary_page_offset !== undefined && Number(meta.dictionary_page_offset) < dpo ? start : dpo
  const end = begin + Number(meta.total_compressed_size)
  const reader = { view, offset: begin }
  const pages = []
  while (reader.offset < end) {
    const at = reader.offset
    const h = parquetHeader(reader)
    const p = {
      type: h.type,
      offset: at,
      header_size: reader.offset - at,
      compressed_page_size: h.compressed_page_size,
      uncompressed_page_size: h.uncompressed_page_size,
    }
    if (h.crc !== undefined) p.crc = h.crc
    if (h.data_page_header) {
      p.num_values = h.data_page_header.num_values
      p.encoding = h.data_page_header.encoding
      p.definition_level_encoding = h.data_page_header.definition_level_encoding
      p.repetition_level_encoding = h.data_page_header.repetition_level_encoding
      if (h.data_page_header.statistics) p.statistics = h.data_page_header.statistics
    }
    if (h.data_page_header_v2) {
      const d = h.data_page_header_v2
      Object.assign(p, {
        num_values: d.num_values, num_nulls: d.num_nulls, num_rows: d.num_rows, encoding: d.encoding,
        definition_levels_byte_length: d.definition_levels_byte_length,
        repetition_levels_byte_length: d.repetition_levels_byte_length,
        is_compressed: d.is_compressed,
      })
      if (d.statistics) p.statistics = d.statistics
    }
    if (h.dictionary_page_header) {
      p.num_values = h.dictionary_page_header.num_values
      p.encoding = h.dictionary_page_header.encoding
    }
    pages.push(p)
    if (!Number.isInteger(h.compressed_page_size) || h.compressed_page_size < 0) {
      throw new Error(`column ${meta.path_in_schema.join('.')}: page at offset ${at} has compressed_page_size ${h.compressed_page_size}`)
    }
    if (reader.offset + h.compressed_page_size > end) {
      throw new Error(`column ${meta.path_in_schema.join('.')}: page at offset ${at} (header ${p.header_size} + ${h.compressed_page_size} bytes) runs past the column chunk end ${end}`)
    }
    reader.offset += h.compressed_page_size
  }
  return pages
}

/**
 * Footer + page summary of a Parquet file (bytes: Uint8Array). Used by read_parquet.mjs
 * (its metadata part), by the writer's stdout summary and by selfcheck.mjs.
 */
export function inspectFile(bytes, { pages = true } = {}) {
  const md = parquetMetadata(toArrayBuffer(bytes))
  const out = {
    version: md.version,
    created_by: md.created_by,
    num_rows: Number(md.num_rows),
    schema: md.schema.map(e => {
      const s = { name: e.name }
      for (const k of ['type', 'type_length', 'repetition_type', 'converted_type', 'logical_type',
        'num_children', 'scale', 'precision', 'field_id']) {
        if (e[k] !== undefined) s[k] = e[k]
      }
      return s
    }),
    row_groups: md.row_groups.map(rg => ({
      num_rows: Number(rg.num_rows),
      total_byte_size: Number(rg.total_byte_size),
      columns: rg.columns.map(c => {
        const m = c.meta_data
        const col = {
          path: m.path_in_schema,
          type: m.type,
          codec: m.codec,
          encodings: m.encodings,
          num_values: Number(m.num_values),
          total_compressed_size: Number(m.total_compressed_size),
          total_uncompressed_size: Number(m.total_uncompressed_size),
          data_page_offset: Number(m.data_page_offset),
        }
        if (m.dictionary_page_offset !== undefined) col.dictionary_page_offset = Number(m.dictionary_page_offset)
        if (m.statistics) col.statistics = m.statistics
        if (m.encoding_stats) col.encoding_stats = m.encoding_stats
        if (c.offset_index_offset !== undefined) col.offset_index_offset = Number(c.offset_index_offset)
        if (c.column_index_offset !== undefined) col.column_index_offset = Number(c.column_index_offset)
        if (pages) col.pages = walkPages(bytes, m)
        return col
      }),
    })),
    key_value_metadata: Object.fromEntries((md.key_value_metadata ?? []).map(kv => [kv.key, kv.value ?? null])),
  }
  return toJsonSafe(out)
}

/** Short per-file feature summary (codecs, page types, encodings, row groups, leaf names). */
export function summarize(info) {
  const codecs = new Set(), pageTypes = new Set(), encodings = new Set()
  let maxPagesPerChunk = 0
  for (const rg of info.row_groups) {
    for (const c of rg.columns) {
      codecs.add(c.codec)
      for (const e of c.encodings) encodings.add(e)
      if (c.pages) {
        maxPagesPerChunk = Math.max(maxPagesPerChunk, c.pages.filter(p => p.type !== 'DICTIONARY_PAGE').length)
        for (const p of c.pages) { pageTypes.add(p.type); if (p.encoding) encodings.add(p.encoding) }
      }
    }
  }
  const leaves = info.schema.filter(e => e.type !== undefined).map(e => e.name)
  return {
    created_by: info.created_by,
    num_rows: info.num_rows,
    row_groups: info.row_groups.length,
    row_group_rows: info.row_groups.map(r => r.num_rows),
    codecs: [...codecs], page_types: [...pageTypes], encodings: [...encodings].sort(),
    max_data_pages_per_chunk: maxPagesPerChunk,
    list_leaf_names: [...new Set(leaves.filter(n => n === 'element' || n === 'item'))],
    dictionary_columns: [...new Set(info.row_groups.flatMap(rg => rg.columns
      .filter(c => c.dictionary_page_offset !== undefined || (c.pages ?? []).some(p => p.type === 'DICTIONARY_PAGE'))
      .map(c => c.path.join('.'))))],
  }
}

// ---------------------------------------------------------------------------------------------
// Minimal Thrift compact-protocol walker that records byte positions (for byte surgery).
// Each field: {id, type, start (offset of the field header), vstart, vend, value?, fields?, elems?}

function readVarint(b, pos) {
  let result = 0n, shift = 0n, p = pos
  for (;;) {
    const byte = b[p++]
    if (byte === undefined) throw new Error('thrift: varint past end')
    result |= BigInt(byte & 0x7f) << shift
    if ((byte & 0x80) === 0) break
    shift += 7n
  }
  return { value: result, end: p }
}
const unzig = v => (v >> 1n) ^ -(v & 1n)

function readValue(b, pos, type, inList) {
  switch (type) {
    case 1: case 2: // bool (in a list: one byte)
      return inList ? { vend: pos + 1, value: b[pos] === 1 } : { vend: pos, value: type === 1 }
    case 3: return { vend: pos + 1, value: b[pos] }
    case 4: case 5: case 6: { const r = readVarint(b, pos); return { vend: r.end, value: unzig(r.value) } }
    case 7: return { vend: pos + 8 }
    case 8: { const r = readVarint(b, pos); const n = Number(r.value); return { vend: r.end + n, value: b.subarray(r.end, r.end + n) } }
    case 9: case 10: {
      const h = b[pos]
      let size = h >> 4, p = pos + 1
      const et = h & 0x0f
      if (size === 15) { const r = readVarint(b, p); size = Number(r.value); p = r.end }
      const elems = []
      for (let i = 0; i < size; i++) {
        const e = readValue(b, p, et, true)
        elems.push({ type: et, vstart: p, ...e })
        p = e.vend
      }
      return { vend: p, elems }
    }
    case 11: {
      const r = readVarint(b, pos); const size = Number(r.value); let p = r.end
      if (size === 0) return { vend: p }
      const kt = b[p] >> 4, vt = b[p] & 0x0f; p++
      for (let i = 0; i < size; i++) { p = readValue(b, p, kt, true).vend; p = readValue(b, p, vt, true).vend }
      return { vend: p }
    }
    case 12: { const s = parseCompactStruct(b, pos); return { vend: s.end, fields: s.fields } }
    default: throw new Error(`thrift: unknown compact type ${type} at ${pos}`)
  }
}

/** Parse a compact-protocol struct at b[offset]; returns {fields, end}. */
export function parseCompactStruct(b, offset) {
  const fields = []
  let p = offset, lastId = 0
  for (;;) {
    const start = p
    const byte = b[p++]
    if (byte === undefined) throw new Error('thrift: struct past end')
    if (byte === 0) break
    const type = byte & 0x0f
    const delta = byte >> 4
    let id
    if (delta) id = lastId + delta
    else { const r = readVarint(b, p); id = Number(unzig(r.value)); p = r.end }
    lastId = id
    const v = readValue(b, p, type, false)
    fields.push({ id, type, start, vstart: p, ...v })
    p = v.vend
  }
  return { fields, end: p }
}

/** Field with the given id in a parsed struct (or undefined). */
export const field = (fields, id) => fields.find(f => f.id === id)

/** Overwrite a zigzag varint in place; the new encoding must have the same byte length. */
export function patchZigzagInPlace(b, f, newValue) {
  const z = (BigInt(newValue) << 1n) ^ (BigInt(newValue) >> 63n)
  const bytes = []
  let v = BigInt.asUintN(64, z)
  do { let byte = Number(v & 0x7fn); v >>= 7n; if (v) byte |= 0x80; bytes.push(byte) } while (v)
  if (bytes.length !== f.vend - f.vstart) throw new Error(`patch: length ${bytes.length} != ${f.vend - f.vstart}`)
  b.set(bytes, f.vstart)
}

/** Locate the footer of a Parquet file: {start, len}. */
export function footerRange(b) {
  const len = new DataView(b.buffer, b.byteOffset, b.byteLength).getUint32(b.length - 8, true)
  return { start: b.length - 8 - len, len }
}

// Parquet enum values used by the byte surgery.
export const ENCODING = { PLAIN: 0, PLAIN_DICTIONARY: 2, RLE: 3, RLE_DICTIONARY: 8 }
export const PTYPE = { BOOLEAN: 0, INT32: 1, INT64: 2, INT96: 3, FLOAT: 4, DOUBLE: 5, BYTE_ARRAY: 6, FIXED_LEN_BYTE_ARRAY: 7 }
