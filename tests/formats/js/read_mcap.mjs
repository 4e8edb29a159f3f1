// Reads an MCAP file with the npm MCAP reader Foxglove and Lichtblick build on (@mcap/core) and
// decodes every message of every channel as Lichtblick's mcap-support does: protobuf with
// protobufjs from the schema record's FileDescriptorSet, json with JSON.parse; zstd and lz4 chunks
// through the WebAssembly decompressors those apps load.  Both readers read the whole file: the
// indexed one (summary section, chunk indexes, messages in log-time order, CRCs checked) and the
// streaming one (records in file order).
//
//     node tests/formats/js/read_mcap.mjs FILE
//
// prints one JSON object: per reader the messages per topic, the chunk compressions and the first
// decoded message of each protobuf channel (uint64 fields as decimal strings); for the streaming
// reader also whether log_time never goes back in file order.  Any read or decode error: one line
// on stderr, exit 1.  The packages come from .venv/npm (installed there by the tests, from
// package-lock.json beside this file).

import { open } from "node:fs/promises";
import { createRequire } from "node:module";
import { fileURLToPath } from "node:url";

function fail(what, e) {
  process.stderr.write(`read_mcap: ${what}: ${String(e?.message ?? e).split("\n")[0]}\n`);
  process.exit(1);
}

const NPM_DIR = fileURLToPath(new URL("../../../.venv/npm/", import.meta.url));
let McapIndexedReader, McapStreamReader, protobuf, FileDescriptorSet, zstd, lz4;
try {
  const require = createRequire(`${NPM_DIR}package.json`);
  ({ McapIndexedReader, McapStreamReader } = require("@mcap/core"));
  protobuf = require("protobufjs");
  ({ FileDescriptorSet } = require("protobufjs/ext/descriptor"));
  zstd = require("@foxglove/wasm-zstd");
  lz4 = require("@foxglove/wasm-lz4");
} catch (e) {
  fail(`${NPM_DIR} (npm ci there, from package-lock.json beside this script)`, e);
}

const STREAM_PIECE = 1 << 16; // the streaming reader gets the file in pieces, as from a network

// Lichtblick's deserializer (toObject with defaults), uint64 kept exact as a decimal string.
const TO_OBJECT = { defaults: true, longs: String };

function decoder(schema, channel) {
  if (channel.messageEncoding === "protobuf" && schema?.encoding === "protobuf") {
    const root = protobuf.Root.fromDescriptor(FileDescriptorSet.decode(schema.data));
    root.resolveAll();
    const type = root.lookupType(schema.name);
    return (data) => {
      const msg = type.decode(data);
      // The same bytes again: no field the schema lacks (protobufjs drops those) and none misread.
      if (Buffer.compare(type.encode(msg).finish(), data) !== 0) {
        throw new Error("it does not re-encode to its own bytes");
      }
      return type.toObject(msg, TO_OBJECT);
    };
  }
  if (channel.messageEncoding === "json" && schema?.encoding === "jsonschema") {
    JSON.parse(new TextDecoder().decode(schema.data));
    return (data) => JSON.parse(new TextDecoder("utf-8", { fatal: true }).decode(data));
  }
  throw new Error(
    `${channel.topic}: no decoder for message encoding ${channel.messageEncoding} with schema encoding ${schema?.encoding}`,
  );
}

// Counts and first messages, one reader's tally.
class Tally {
  constructor() {
    this.topics = {};
    this.first = {};
    this.compression = new Set();
    this.decoders = new Map();
  }

  message(schema, channel, msg) {
    let decode = this.decoders.get(channel.id);
    if (!decode) {
      decode = decoder(schema, channel);
      this.decoders.set(channel.id, decode);
    }
    let value;
    try {
      value = decode(msg.data);
    } catch (e) {
      throw new Error(`${channel.topic} message at log_time ${msg.logTime}: ${e.message}`);
    }
    this.topics[channel.topic] = (this.topics[channel.topic] ?? 0) + 1;
    if (channel.messageEncoding === "protobuf" && !(channel.topic in this.first)) {
      this.first[channel.topic] = value;
    }
  }

  result() {
    return { topics: this.topics, first: this.first, compression: [...this.compression].sort() };
  }
}

async function readIndexed(fh, decompressHandlers) {
  const readable = {
    size: async () => BigInt((await fh.stat()).size),
    read: async (offset, size) => {
      const buf = new Uint8Array(Number(size));
      await fh.read(buf, 0, buf.length, Number(offset));
      return buf;
    },
  };
  const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
  const tally = new Tally();
  for (const chunk of reader.chunkIndexes) tally.compression.add(chunk.compression || "none");
  for await (const msg of reader.readMessages({ validateCrcs: true })) {
    const channel = reader.channelsById.get(msg.channelId);
    tally.message(reader.schemasById.get(channel.schemaId), channel, msg);
  }
  return tally.result();
}

async function readStream(fh, decompressHandlers) {
  const reader = new McapStreamReader({ decompressHandlers, includeChunks: true, validateCrcs: true });
  const schemas = new Map();
  const channels = new Map();
  const tally = new Tally();
  let last = -1n;
  let ordered = true;
  const buf = new Uint8Array(STREAM_PIECE);
  for (let pos = 0; ; ) {
    const { bytesRead } = await fh.read(buf, 0, buf.length, pos);
    if (bytesRead === 0) break;
    pos += bytesRead;
    reader.append(buf.subarray(0, bytesRead));
    for (let rec; (rec = reader.nextRecord()); ) {
      if (rec.type === "Schema") schemas.set(rec.id, rec);
      else if (rec.type === "Channel") channels.set(rec.id, rec);
      else if (rec.type === "Chunk") tally.compression.add(rec.compression || "none");
      else if (rec.type === "Message") {
        const channel = channels.get(rec.channelId);
        tally.message(schemas.get(channel.schemaId), channel, rec);
        ordered &&= rec.logTime >= last;
        last = rec.logTime;
      }
    }
  }
  if (!reader.done()) throw new Error("the file ends before its footer and closing magic");
  return { ...tally.result(), log_time_non_decreasing: ordered };
}

async function main(path) {
  await Promise.all([zstd.isLoaded, lz4.isLoaded]);
  const decompressHandlers = {
    zstd: (data, size) => zstd.decompress(data, Number(size)),
    lz4: (data, size) => lz4(data, Number(size)),
  };
  const fh = await open(path);
  try {
    const indexed = await readIndexed(fh, decompressHandlers);
    const stream = await readStream(fh, decompressHandlers);
    process.stdout.write(JSON.stringify({ indexed, stream }) + "\n");
  } finally {
    await fh.close();
  }
}

if (process.argv.length !== 3) {
  process.stderr.write("usage: node read_mcap.mjs FILE\n");
  process.exit(2);
}
main(process.argv[2]).catch((e) => fail(process.argv[2], e));
