// Checks config/foxglove-layout.json against a run's record.mcap: the layout is well formed (its mosaic tree names
// exactly the panels configured), every topic a panel reads is a channel of the record, and every Plot path,
// evaluated on every message of its topic decoded with the channel's omgidl schema, yields finite numbers; the
// c^ plot's values are exactly record.csv's c^ column for axis 0. Message paths are Foxglove's syntax; this
// checker evaluates the part of it the layout uses (topic, .field, [:], {field==number}) and refuses the rest,
// so a path it cannot check fails rather than passes. Prints a JSON summary; exits 1 on a failure.
//   node check_layout.mjs RUN_DIR LAYOUT_JSON
import { McapIndexedReader } from "@mcap/core";
import { parseIDL } from "@foxglove/omgidl-parser";
import { MessageReader } from "@foxglove/omgidl-serialization";
import { open, readFile } from "node:fs/promises";

const [dir, layoutFile] = process.argv.slice(2);
const failures = [];
const check = (ok, what) => { if (!ok) failures.push(what); };
const layout = JSON.parse(await readFile(layoutFile, "utf8"));

// The mosaic tree: leaves are panel ids, inner nodes {first, second, direction}.
const leaves = [];
const walk = (node) => {
  if (typeof node === "string") { leaves.push(node); return; }
  check(node && node.first !== undefined && node.second !== undefined && ["row", "column"].includes(node.direction),
        `layout node ${JSON.stringify(node).slice(0, 60)}: needs first, second and a direction`);
  if (node?.first !== undefined) walk(node.first);
  if (node?.second !== undefined) walk(node.second);
};
walk(layout.layout);
const configured = Object.keys(layout.configById ?? {});
check(leaves.length === configured.length && leaves.every((id) => configured.includes(id)),
      `the tree's panels ${leaves} are the configured ones ${configured}`);

// A message path in the subset: topic, then .field, [:] and {field==number}.
function parsePath(path) {
  const m = /^([a-zA-Z0-9_/-]+)(.*)$/.exec(path);
  if (!m) return undefined;
  const parts = [];
  let rest = m[2];
  while (rest.length > 0) {
    let p;
    if ((p = /^\.([a-zA-Z0-9_]+)/.exec(rest))) parts.push({ field: p[1] });
    else if ((p = /^\[:\]/.exec(rest))) parts.push({ all: true });
    else if ((p = /^\{([a-zA-Z0-9_]+)==(-?[0-9.]+)\}/.exec(rest))) parts.push({ where: p[1], equals: Number(p[2]) });
    else return undefined;
    rest = rest.slice(p[0].length);
  }
  return { topic: m[1], parts };
}
function evaluate(values, parts) {
  for (const part of parts) {
    if (part.field) values = values.map((v) => (v == null ? undefined : v[part.field]));
    else if (part.all) values = values.flatMap((v) => (Array.isArray(v) ? v : [undefined]));
    else values = values.filter((v) => v != null && Number(v[part.where]) === part.equals);
  }
  return values;
}

// The record: channels, schemas, and every message decoded once.
const handle = await open(`${dir}/record.mcap`, "r");
const size = (await handle.stat()).size;
const reader = await McapIndexedReader.Initialize({
  readable: {
    size: async () => BigInt(size),
    read: async (offset, length) => {
      const buf = new Uint8Array(Number(length));
      await handle.read(buf, 0, Number(length), Number(offset));
      return buf;
    },
  },
});
const decoders = new Map(), topics = new Map();
for (const [id, channel] of reader.channelsById) {
  const schema = reader.schemasById.get(channel.schemaId);
  decoders.set(id, new MessageReader(schema.name, parseIDL(new TextDecoder().decode(schema.data))));
  topics.set(channel.topic, []);
}
for await (const m of reader.readMessages()) {
  topics.get(reader.channelsById.get(m.channelId).topic).push(decoders.get(m.channelId).readMessage(m.data));
}
await handle.close();

const plotted = {};
let cHat;
for (const [id, config] of Object.entries(layout.configById ?? {})) {
  const kind = id.split("!")[0];
  if (kind === "RawMessages") {
    check(topics.has(config.topicPath), `${id}: ${config.topicPath} is not a channel of the record`);
    continue;
  }
  check(kind === "Plot", `${id}: a panel this checker does not know`);
  check(config.xAxisVal === "timestamp", `${id}: plots against time`);
  for (const p of config.paths ?? []) {
    const parsed = parsePath(p.value);
    if (!parsed) { failures.push(`${id}: ${p.value} is outside the syntax checked here`); continue; }
    if (!topics.has(parsed.topic)) { failures.push(`${id}: ${parsed.topic} is not a channel of the record`); continue; }
    const values = evaluate(topics.get(parsed.topic), parsed.parts);
    const numbers = values.map((v) => (typeof v === "bigint" ? Number(v) : v));
    check(numbers.length > 0, `${id}: ${p.value} selects nothing`);
    const bad = numbers.filter((v) => typeof v !== "number" || !Number.isFinite(v));
    check(bad.length === 0, `${id}: ${p.value} gives ${bad.length} values that are not finite numbers`);
    plotted[p.value] = numbers.length;
    if (p.value.endsWith(".c_hat")) cHat = numbers;
  }
}

// The c^ plot is record.csv's c^ of axis 0, value for value.
const lines = (await readFile(`${dir}/record.csv`, "utf8")).trim().split("\n");
const header = lines[0].split(",");
const axisAt = header.indexOf("axis"), cAt = header.indexOf("c_hat");
const csv = lines.slice(1).map((l) => l.split(",")).filter((f) => Number(f[axisAt]) === 0).map((f) => Number(f[cAt]));
check(cHat !== undefined, "the layout plots c^");
if (cHat) {
  const sorted = (a) => [...a].sort((x, y) => x - y);
  const [a, b] = [sorted(cHat), sorted(csv)];
  check(a.length === b.length && a.every((v, i) => Math.abs(v - b[i]) <= 1e-9 * Math.max(1, Math.abs(v))),
        `the c^ plot has ${a.length} values, record.csv ${b.length} rows of axis 0, and they must agree`);
}
console.log(JSON.stringify({ panels: configured.length, plotted, failures: failures.slice(0, 20) }));
process.exit(failures.length === 0 ? 0 : 1);
