// Reads a run's record.mcap with the reference readers (@mcap/core: the indexed reader, which checks the summary's
// CRC, and the stream reader, which checks every chunk's CRC), decodes every message with its channel's omgidl
// schema (@foxglove/omgidl-parser, -serialization), and compares the controller's status with record.csv: the
// ticks in the MCAP are exactly the rows of the CSV, with the same c^. Prints a JSON summary; exits 1 on a mismatch.
//   node check_mcap.mjs RUN_DIR
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { parseIDL } from "@foxglove/omgidl-parser";
import { MessageReader } from "@foxglove/omgidl-serialization";
import { open, readFile } from "node:fs/promises";

const dir = process.argv[2];
const failures = [];
const check = (ok, what) => { if (!ok) failures.push(what); };

const handle = await open(`${dir}/record.mcap`, "r");
const size = (await handle.stat()).size;
const readable = {
  size: async () => BigInt(size),
  read: async (offset, length) => {
    const buf = new Uint8Array(Number(length));
    await handle.read(buf, 0, Number(length), Number(offset));
    return buf;
  },
};
const indexed = await McapIndexedReader.Initialize({ readable });
const decoders = new Map();
for (const [id, channel] of indexed.channelsById) {
  const schema = indexed.schemasById.get(channel.schemaId);
  check(schema?.encoding === "omgidl" && channel.messageEncoding === "cdr", `channel ${channel.topic}: encodings`);
  decoders.set(id, new MessageReader(schema.name, parseIDL(new TextDecoder().decode(schema.data))));
}

// Every message, decoded; the status ticks by (controller, seq) and axis.
const ticks = new Map();
let messages = 0;
const byTopic = {};
for await (const m of indexed.readMessages()) {
  const channel = indexed.channelsById.get(m.channelId);
  const message = decoders.get(m.channelId).readMessage(m.data);
  ++messages;
  byTopic[channel.topic] = (byTopic[channel.topic] ?? 0) + 1;
  if (channel.topic !== "tribo/controller_status") continue;
  let row = 0;
  for (const t of message.ticks) {
    for (let i = 0; i < t.axis_count; ++i) {
      const a = message.axes[row++];
      ticks.set(`${t.seq}/${a.axis}`, a.c_hat);
    }
  }
}
check(BigInt(messages) === indexed.statistics?.messageCount, "the statistics count every message");

// The stream reader over the whole file: every record parses and every chunk's CRC holds.
const stream = new McapStreamReader({ validateCrcs: true });
stream.append(await readFile(`${dir}/record.mcap`));
let streamed = 0;
for (let r; (r = stream.nextRecord()); ) if (r.type === "Message") ++streamed;
check(stream.done(), "the stream reader reaches the end magic");
check(streamed === messages, `the stream reader finds ${streamed} messages, the index ${messages}`);

// record.csv: one row per axis of each tick.
const lines = (await readFile(`${dir}/record.csv`, "utf8")).trim().split("\n");
const header = lines[0].split(",");
const col = (name) => header.indexOf(name);
const [seqAt, axisAt, cAt] = [col("status_seq"), col("axis"), col("c_hat")];
let matched = 0;
for (const line of lines.slice(1)) {
  const f = line.split(",");
  const key = `${f[seqAt]}/${f[axisAt]}`;
  if (!ticks.has(key)) { failures.push(`tick ${key} of record.csv is not in record.mcap`); continue; }
  const a = ticks.get(key), b = Number(f[cAt]);
  check((Number.isNaN(a) && Number.isNaN(b)) || Math.abs(a - b) <= 1e-9 * Math.max(1, Math.abs(a)), `c^ of ${key}`);
  ++matched;
}
check(matched === ticks.size, `record.csv has ${matched} rows, record.mcap ${ticks.size} axis ticks`);
await handle.close();
console.log(JSON.stringify({ messages, by_topic: byTopic, status_rows: ticks.size, csv_rows: lines.length - 1,
                             failures: failures.slice(0, 20) }));
process.exit(failures.length === 0 ? 0 : 1);
