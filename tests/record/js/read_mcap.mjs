// Independent check of an OpenMaster MCAP recording with @mcap/core (not our reader).
//
//   node read_mcap.mjs <file.mcap> <expected.json>
//
// expected.json (written by tests/record/js_reader_test.cpp) lists the schemas, channels,
// per-channel message counts and per-channel CRC-32 of the concatenated payloads. With
// "truncated": true the file is a cut-short copy: only the streaming reader is used and the
// messages it yields must be exactly the expected ones (those in complete chunks).
//
// Checks: summary CRC and chunk CRCs (validated by @mcap/core), the data-section CRC
// (computed here), every schema/channel, message counts per channel and in total, payload CRCs,
// and that the indexed and the streaming reader see the same messages. Prints one JSON line and
// exits 0 when everything matches, 1 otherwise.
import { readFile } from "node:fs/promises";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { crc32, crc32Init, crc32Update, crc32Final } from "@foxglove/crc";
import { decompress } from "fzstd";

const [file, expectedPath] = process.argv.slice(2);
if (!file || !expectedPath) {
  console.error("usage: node read_mcap.mjs <file.mcap> <expected.json>");
  process.exit(2);
}
const bytes = new Uint8Array(await readFile(file));
const expected = JSON.parse(await readFile(expectedPath, "utf8"));
const decompressHandlers = {
  zstd: (buffer, decompressedSize) => {
    const out = decompress(buffer, new Uint8Array(Number(decompressedSize)));
    if (out.byteLength !== Number(decompressedSize)) throw new Error("zstd size mismatch");
    return out;
  },
};

const problems = [];
const check = (cond, what) => {
  if (!cond) problems.push(what);
};

class PayloadTally {
  constructor() {
    this.count = new Map();
    this.crc = new Map();
    this.lastLog = new Map();
  }
  add(channelId, logTime, data) {
    this.count.set(channelId, (this.count.get(channelId) ?? 0) + 1);
    this.crc.set(channelId, crc32Update(this.crc.get(channelId) ?? crc32Init(), data));
    const last = this.lastLog.get(channelId);
    if (last !== undefined && logTime < last) problems.push(`channel ${channelId} log time goes back`);
    this.lastLog.set(channelId, logTime);
  }
  compare(label) {
    let total = 0;
    for (const [id, n] of Object.entries(expected.channel_counts)) {
      const got = this.count.get(Number(id)) ?? 0;
      total += got;
      check(got === n, `${label}: channel ${id}: ${got} messages, expected ${n}`);
      const crc = this.crc.has(Number(id)) ? crc32Final(this.crc.get(Number(id))) : 0;
      check(crc === expected.channel_crcs[id], `${label}: channel ${id}: payload CRC ${crc}, expected ${expected.channel_crcs[id]}`);
    }
    for (const id of this.count.keys()) {
      check(String(id) in expected.channel_counts, `${label}: unexpected channel ${id}`);
    }
    return total;
  }
}

function checkSchemasAndChannels(label, schemasById, channelsById) {
  check(schemasById.size === expected.schemas.length, `${label}: ${schemasById.size} schemas, expected ${expected.schemas.length}`);
  for (const s of expected.schemas) {
    const got = schemasById.get(s.id);
    check(got !== undefined, `${label}: schema ${s.id} missing`);
    if (!got) continue;
    check(got.name === s.name && got.encoding === s.encoding, `${label}: schema ${s.id} name/encoding`);
    check(new TextDecoder().decode(got.data) === s.data, `${label}: schema ${s.id} data differs`);
  }
  check(channelsById.size === expected.channels.length, `${label}: ${channelsById.size} channels, expected ${expected.channels.length}`);
  for (const c of expected.channels) {
    const got = channelsById.get(c.id);
    check(got !== undefined, `${label}: channel ${c.id} missing`);
    if (!got) continue;
    check(got.topic === c.topic, `${label}: channel ${c.id} topic ${got.topic}`);
    check(got.schemaId === c.schema_id, `${label}: channel ${c.id} schema id`);
    check(got.messageEncoding === c.message_encoding, `${label}: channel ${c.id} encoding`);
    for (const k of c.metadata_keys) check(got.metadata.has(k), `${label}: channel ${c.id} lacks metadata ${k}`);
  }
}

const result = { file, truncated: !!expected.truncated };

// 1. Streaming reader: every record in file order; chunk CRCs validated by @mcap/core.
{
  const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
  stream.append(bytes);
  const schemas = new Map();
  const channels = new Map();
  const tally = new PayloadTally();
  const records = {};
  let header;
  let dataEndCrc;
  let offsetOfDataEnd;
  try {
    for (let r; (r = stream.nextRecord()); ) {
      records[r.type] = (records[r.type] ?? 0) + 1;
      if (r.type === "Header") header = r;
      else if (r.type === "Schema") schemas.set(r.id, r);
      else if (r.type === "Channel") channels.set(r.id, r);
      else if (r.type === "Message") tally.add(r.channelId, r.logTime, r.data);
      else if (r.type === "DataEnd") dataEndCrc = r.dataSectionCrc;
    }
  } catch (e) {
    problems.push(`stream reader: ${e.message}`);
  }
  check(header?.profile === expected.profile, `profile ${header?.profile}`);
  checkSchemasAndChannels("stream", schemas, channels);
  result.stream_messages = tally.compare("stream");
  result.records = records;
  if (!expected.truncated) {
    check(stream.done(), "stream reader did not reach the footer");
    // Data End is the 13-byte record right before the summary (footer.summaryStart).
    const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
    const footerAt = bytes.byteLength - 8 - 29;
    const summaryStart = Number(view.getBigUint64(footerAt + 9, true));
    offsetOfDataEnd = summaryStart - 13;
    check(bytes[offsetOfDataEnd] === 0x0f, "no Data End before the summary");
    const crc = crc32(bytes.subarray(0, offsetOfDataEnd));
    check(dataEndCrc !== undefined && dataEndCrc !== 0, "Data End has no CRC");
    check(crc === dataEndCrc, `data section CRC ${crc}, Data End says ${dataEndCrc}`);
    result.data_section_crc = crc;
  }
}

// 2. Indexed reader: summary (its CRC checked by @mcap/core), then messages through the chunk
// and message indexes.
if (!expected.truncated) {
  const readable = {
    size: async () => BigInt(bytes.byteLength),
    read: async (offset, length) => bytes.subarray(Number(offset), Number(offset + length)),
  };
  try {
    const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
    checkSchemasAndChannels("indexed", reader.schemasById, reader.channelsById);
    const stats = reader.statistics;
    check(stats !== undefined, "no Statistics record");
    check(Number(stats?.messageCount) === expected.message_count, `statistics: ${stats?.messageCount} messages`);
    check(stats?.chunkCount === expected.chunk_count, `statistics: ${stats?.chunkCount} chunks`);
    check(reader.chunkIndexes.length === expected.chunk_count, `${reader.chunkIndexes.length} chunk indexes`);
    for (const [id, n] of Object.entries(expected.channel_counts)) {
      check(Number(stats?.channelMessageCounts.get(Number(id))) === n, `statistics: channel ${id} count`);
    }
    const tally = new PayloadTally();
    for await (const m of reader.readMessages({ validateCrcs: true })) tally.add(m.channelId, m.logTime, m.data);
    result.indexed_messages = tally.compare("indexed");
    result.summary_crc_checked = reader.footer.summaryCrc !== 0;
    check(result.summary_crc_checked, "footer has no summary CRC");
  } catch (e) {
    problems.push(`indexed reader: ${e.message}`);
  }
}

result.ok = problems.length === 0;
result.problems = problems;
console.log(JSON.stringify(result));
process.exit(result.ok ? 0 : 1);
