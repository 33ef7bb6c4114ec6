#!/usr/bin/env node
// read_parquet.mjs: read one Parquet file with an independent reader (hyparquet, with
// hyparquet-compressors for ZSTD/GZIP/BROTLI/LZ4) and print ONE JSON object on stdout.
//
// Usage: node read_parquet.mjs FILE [--no-pages] [--no-values] [--lenient]
//
// Output:
//   {"num_rows", "version", "created_by",
//    "schema": [{name, type?, type_length?, repetition_type?, converted_type?, logical_type?,
//                num_children?}, ...]                     (flattened schema, root first)
//    "row_groups": [{num_rows, total_byte_size, columns: [{path, type, codec, encodings,
//                num_values, total_compressed_size, total_uncompressed_size, data_page_offset,
//                dictionary_page_offset?, statistics?, encoding_stats?, offset_index_offset?,
//                column_index_offset?, pages: [{type, offset, header_size, compressed_page_size,
//                uncompressed_page_size, num_values, encoding, ... v2: num_rows, num_nulls,
//                definition_levels_byte_length, repetition_levels_byte_length, is_compressed}]}]}],
//    "key_value_metadata": {key: value},
//    "columns": {"<top-level column name>": [values in row order]}}
//   Lists are arrays, int64 are numbers (strings if |v| > 2^53), NaN/Infinity/-Infinity/-0.0 are
//   the strings "NaN"/"Infinity"/"-Infinity"/"-0", null stays null, BYTE_ARRAY without UTF8 annotation is
//   {"hex": "..."}. --no-pages drops the page lists, --no-values drops "columns".
// Footer consistency checks (skipped with --lenient; hyparquet alone does not make them, and they
// catch writer bugs): magic at both ends; every ColumnMetaData.type equals its schema leaf's
// type; ColumnMetaData.path_in_schema names a leaf; row-group num_rows add up to
// FileMetaData.num_rows; each chunk's page headers fill exactly total_compressed_size bytes and
// their num_values add up to ColumnMetaData.num_values; v2 page num_rows add up to the row
// group's num_rows; the dictionary page (if any) comes first; rows read == num_rows.
// Exit status: 0 on success; 1 with a message on stderr when the file cannot be read or fails a
// check; 2 on usage.

import fs from 'node:fs'
import { parquetReadObjects } from 'hyparquet'
import { compressors } from 'hyparquet-compressors'
import { inspectFile, toArrayBuffer, toJsonSafe } from './lib/common.mjs'

async function main() {
  const argv = process.argv.slice(2)
  const opts = { pages: true, values: true, lenient: false }
  const files = []
  for (const a of argv) {
    if (a === '--no-pages') opts.pages = false
    else if (a === '--no-values') opts.values = false
    else if (a === '--lenient') opts.lenient = true
    else if (a.startsWith('--')) { process.stderr.write(`read_parquet: unknown option ${a}\n`); process.exit(2) }
    else files.push(a)
  }
  if (files.length !== 1) { process.stderr.write('usage: read_parquet.mjs FILE [--no-pages] [--no-values] [--lenient]\n'); process.exit(2) }

  let bytes
  try { bytes = new Uint8Array(fs.readFileSync(files[0])) } catch (e) {
    process.stderr.write(`read_parquet: cannot open ${files[0]}: ${e.message}\n`); process.exit(1)
  }
  try {
    if (bytes.length < 12) throw new Error(`file too short (${bytes.length} bytes)`)
    const magic = (o) => String.fromCharCode(...bytes.subarray(o, o + 4))
    if (magic(0) !== 'PAR1') throw new Error(`bad leading magic ${JSON.stringify(magic(0))}`)
    if (magic(bytes.length - 4) !== 'PAR1') throw new Error(`bad trailing magic ${JSON.stringify(magic(bytes.length - 4))}`)
    const info = inspectFile(bytes, { pages: opts.pages || !opts.lenient })
    if (!opts.lenient) checkFooter(info)
    if (!opts.pages) for (const rg of info.row_groups) for (const c of rg.columns) delete c.pages
    const out = { num_rows: info.num_rows, version: info.version, created_by: info.created_by, schema: info.schema,
      row_groups: info.row_groups, key_value_metadata: info.key_value_metadata }
    if (opts.values) {
      const rows = await parquetReadObjects({ file: toArrayBuffer(bytes), compressors })
      if (!opts.lenient && rows.length !== info.num_rows) throw new Error(`read ${rows.length} rows, footer says ${info.num_rows}`)
      // top-level columns = direct children of the root, in schema order
      const names = []
      let i = 1
      const skip = (k) => { const n = info.schema[k].num_children ?? 0; let j = k + 1; for (let c = 0; c < n; c++) j = skip(j); return j }
      while (i < info.schema.length) { names.push(info.schema[i].name); i = skip(i) }
      out.columns = Object.fromEntries(names.map(n => [n, rows.map(r => toJsonSafe(r[n]))]))
    }
    process.stdout.write(JSON.stringify(out) + '\n')
  } catch (e) {
    process.stderr.write(`read_parquet: ${files[0]}: ${e && e.message ? e.message : e}\n`)
    process.exit(1)
  }
}

/** Cross-checks of the footer against the schema and the page headers (see the top comment). */
function checkFooter(info) {
  // leaves of the schema tree with their dotted paths
  const leaves = new Map()
  let k = 1
  const walk = (prefix) => {
    const e = info.schema[k++]
    const p = [...prefix, e.name]
    if (e.num_children === undefined || e.num_children === 0) {
      if (e.type === undefined) throw new Error(`schema leaf ${p.join('.')} has no physical type`)
      leaves.set(JSON.stringify(p), e)
    } else for (let c = 0; c < e.num_children; c++) walk(p)
  }
  const root = info.schema[0]
  for (let c = 0; c < (root.num_children ?? 0); c++) walk([])
  if (k !== info.schema.length) throw new Error(`schema has ${info.schema.length} elements, the tree uses ${k}`)
  let total = 0
  info.row_groups.forEach((rg, r) => {
    total += rg.num_rows
    if (rg.columns.length !== leaves.size) throw new Error(`row group ${r}: ${rg.columns.length} column chunks for ${leaves.size} schema leaves`)
    for (const c of rg.columns) {
      const where = `row group ${r} column ${c.path.join('.')}`
      const leaf = leaves.get(JSON.stringify(c.path))
      if (!leaf) throw new Error(`${where}: path_in_schema is not a schema leaf`)
      if (leaf.type !== c.type) throw new Error(`${where}: ColumnMetaData.type ${c.type} != schema type ${leaf.type}`)
      const pages = c.pages
      let bytes = 0, values = 0, v2rows = 0, v2 = false
      pages.forEach((p, i) => {
        if (!(p.compressed_page_size >= 0)) throw new Error(`${where}: page ${i} has compressed_page_size ${p.compressed_page_size}`)
        if (p.type === 'DICTIONARY_PAGE' && i !== 0) throw new Error(`${where}: dictionary page at position ${i}`)
        if (p.type === 'DATA_PAGE' || p.type === 'DATA_PAGE_V2') values += p.num_values
        else if (p.type !== 'DICTIONARY_PAGE') throw new Error(`${where}: unexpected page type ${p.type}`)
        if (p.type === 'DATA_PAGE_V2') { v2 = true; v2rows += p.num_rows }
        bytes += p.header_size + p.compressed_page_size
      })
      if (bytes !== c.total_compressed_size) throw new Error(`${where}: pages span ${bytes} bytes, total_compressed_size ${c.total_compressed_size}`)
      if (values !== c.num_values) throw new Error(`${where}: pages hold ${values} values, num_values ${c.num_values}`)
      if (v2 && pages.every(p => p.type !== 'DATA_PAGE') && v2rows !== rg.num_rows) throw new Error(`${where}: v2 pages hold ${v2rows} rows, row group ${rg.num_rows}`)
      if (c.dictionary_page_offset !== undefined && pages[0]?.type !== 'DICTIONARY_PAGE') throw new Error(`${where}: dictionary_page_offset set but the first page is ${pages[0]?.type}`)
    }
  })
  if (total !== info.num_rows) throw new Error(`row groups hold ${total} rows, FileMetaData.num_rows ${info.num_rows}`)
}

main()
