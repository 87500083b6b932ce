// An independent MCAP reader (Foxglove's @mcap/core, the reference TypeScript implementation) over
// a file liod wrote: prints one JSON object with what its indexed reader (summary, chunk and
// message indexes, log-time order) and its stream reader (every record, CRCs checked) found.
// Usage: node read_mcap.mjs FILE.mcap   (NODE_PATH or a node_modules beside names @mcap/core)
import { execFileSync } from "node:child_process";
import { openSync, readSync, fstatSync, readFileSync } from "node:fs";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";

// zstd / lz4 (frame) chunks through the Debian CLIs, as @mcap/core leaves decompression to us.
const cli = (tool) => (buffer, size) => {
  const out = execFileSync(tool, ["-d", "-c", "-q"], { input: buffer, maxBuffer: 1 << 30 });
  if (BigInt(out.length) !== size) throw new Error(`${tool}: ${out.length} bytes, not ${size}`);
  return new Uint8Array(out.buffer, out.byteOffset, out.length);
};
const decompressHandlers = { zstd: cli("zstd"), lz4: cli("lz4") };
const hex = (u8) => Buffer.from(u8).toString("hex");

const path = process.argv[2];
const fd = openSync(path, "r");
const readable = {
  size: async () => BigInt(fstatSync(fd).size),
  read: async (offset, size) => {
    const b = Buffer.alloc(Number(size));
    readSync(fd, b, 0, Number(size), Number(offset));
    return new Uint8Array(b.buffer, b.byteOffset, b.length);
  },
};

const indexed = await McapIndexedReader.Initialize({ readable, decompressHandlers });
const channels = [...indexed.channelsById.values()].map((c) => ({
  id: c.id,
  topic: c.topic,
  messageEncoding: c.messageEncoding,
  schemaName: indexed.schemasById.get(c.schemaId)?.name,
  schemaEncoding: indexed.schemasById.get(c.schemaId)?.encoding,
  schema: Buffer.from(indexed.schemasById.get(c.schemaId)?.data ?? []).toString(),
}));
const counts = {};
for (const [id, n] of indexed.statistics?.channelMessageCounts ?? []) counts[id] = Number(n);
const messages = [];
for await (const m of indexed.readMessages({ validateCrcs: true })) {
  messages.push([m.channelId, m.logTime.toString(), hex(m.data)]);
}

const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
stream.append(new Uint8Array(readFileSync(path)));
const records = {};
let streamMessages = 0;
for (let r; (r = stream.nextRecord()); ) {
  records[r.type] = (records[r.type] ?? 0) + 1;
  if (r.type === "Message") ++streamMessages;
}
console.log(
  JSON.stringify({
    profile: indexed.header.profile,
    library: indexed.header.library,
    chunks: indexed.chunkIndexes.length,
    statistics_messages: Number(indexed.statistics?.messageCount ?? -1),
    counts,
    channels,
    messages,
    stream: { done: stream.done(), messages: streamMessages, records },
  }),
);
