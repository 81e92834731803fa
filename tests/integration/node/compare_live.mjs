// What check_live.mjs's good client decoded against the run's record: every tick it got is in record.csv with the
// same c^ (axis 0), the record lost nothing, and the monitor counted the bad clients' requests.
//   node compare_live.mjs LIVE_JSON RUN_DIR UP_LOG
import { readFile } from "node:fs/promises";

const [liveFile, dir, logFile] = process.argv.slice(2);
const live = JSON.parse(await readFile(liveFile, "utf8"));
const summary = JSON.parse(await readFile(`${dir}/summary.json`, "utf8"));
const log = await readFile(logFile, "utf8");
const lines = (await readFile(`${dir}/record.csv`, "utf8")).trim().split("\n");
const header = lines[0].split(",");
const [seqAt, axisAt, cAt] = ["status_seq", "axis", "c_hat"].map((n) => header.indexOf(n));
const csv = new Map();
for (const line of lines.slice(1)) {
  const f = line.split(",");
  if (f[axisAt] === "0") csv.set(f[seqAt], Number(f[cAt]));
}
const failures = [];
let same = 0;
for (const [seq, c] of Object.entries(live.ticks)) {
  const r = csv.get(seq);
  if (r === undefined) failures.push(`tick ${seq} is not in record.csv`);
  else if (Math.abs(r - c) > 1e-9 * Math.max(1, Math.abs(c))) failures.push(`tick ${seq}: c^ ${c} live, ${r} recorded`);
  else ++same;
}
if (same < 1000) failures.push(`only ${same} ticks matched (about 5 s at 1 kHz expected)`);
if (summary.record.samples_lost !== 0) failures.push(`the record lost ${summary.record.samples_lost} samples`);
const counted = log.match(/live view: (\d+) clients, (\d+) frames sent, (\d+) dropped[^,]*, (\d+) bad requests/);
if (!counted) failures.push("the monitor did not report the live view's counts");
else if (Number(counted[4]) < 4) failures.push(`the monitor counted ${counted[4]} bad requests, 4 or more were sent`);
for (const want of ["garbage", "unmasked", "unknown_channel", "never_reads"]) {
  if (!live.bad_clients[want]) failures.push(`bad client ${want} did not run`);
}
if (live.bad_clients.unknown_channel !== "refused with a status") failures.push("no status for the unknown channel");
if (live.channels.length !== 5 || live.channels.some((c) => c.encoding !== "cdr" || c.schemaEncoding !== "omgidl")) {
  failures.push("the advertised channels are not the five tribo topics as cdr with omgidl schemas");
}
console.log(JSON.stringify({ ticks_matched: same, record_rows: csv.size, counts: counted?.[0], failures }));
process.exit(failures.length === 0 ? 0 : 1);
