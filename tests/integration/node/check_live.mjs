// Clients of tribo-monitor's live view during a run (issue 18, item 1), with the reference client
// (@foxglove/ws-protocol over ws) and raw sockets for the bad ones:
//   - a good client checks serverInfo and the advertised channels (cdr, omgidl schemas that parse), subscribes to
//     the controller's status with an id of its own choosing, and decodes every message it gets;
//   - bad clients at the same time: one sends garbage instead of a handshake, one sends an unmasked frame, one
//     subscribes to a channel that does not exist and sends JSON that is no request, one subscribes to everything
//     and never reads, and one connects and disconnects 20 times.
// Writes what the good client decoded (tick seq -> c^ of axis 0) as JSON to OUT; exits 1 if it got nothing.
//   node check_live.mjs PORT SECONDS OUT
import wsProtocol from "@foxglove/ws-protocol";
import { parseIDL } from "@foxglove/omgidl-parser";
import { MessageReader } from "@foxglove/omgidl-serialization";
import { writeFile } from "node:fs/promises";
import net from "node:net";
import WebSocket from "ws";

const { FoxgloveClient } = wsProtocol;  // a CommonJS package

const [port, seconds, out] = [Number(process.argv[2]), Number(process.argv[3]), process.argv[4]];
const url = `ws://127.0.0.1:${port}`;
const result = { server_info: null, channels: [], ticks: {}, messages: 0, bad_clients: {}, errors: [] };
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// Connects a raw TCP client, retrying while the monitor starts.
async function raw(handler) {
  for (let i = 0; i < 50; ++i) {
    const ok = await new Promise((resolve) => {
      const s = net.connect(port, "127.0.0.1", () => { handler(s); resolve(true); });
      s.on("error", () => resolve(false));
    });
    if (ok) return;
    await sleep(100);
  }
}
const handshake = "GET / HTTP/1.1\r\nHost: x\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n" +
  "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n" +
  "Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n";
function masked(text) {  // a client text frame, masked as RFC 6455 requires
  const payload = Buffer.from(text);
  const key = Buffer.from([1, 2, 3, 4]);
  const head = payload.length < 126 ? Buffer.from([0x81, 0x80 | payload.length])
                                    : Buffer.from([0x81, 0x80 | 126, payload.length >> 8, payload.length & 255]);
  return Buffer.concat([head, key, Buffer.from(payload.map((b, i) => b ^ key[i % 4]))]);
}

// The good client.
async function good() {
  let ws;
  for (let i = 0; i < 50; ++i) {
    ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
    const opened = await new Promise((r) => { ws.once("open", () => r(true)); ws.once("error", () => r(false)); });
    if (opened) break;
    await sleep(100);
  }
  const client = new FoxgloveClient({ ws });
  const readers = new Map();
  client.on("serverInfo", (info) => { result.server_info = info; });
  client.on("advertise", (channels) => {
    for (const c of channels) {
      result.channels.push({ id: c.id, topic: c.topic, encoding: c.encoding, schemaName: c.schemaName,
                             schemaEncoding: c.schemaEncoding });
      try {
        readers.set(c.id, new MessageReader(c.schemaName, parseIDL(c.schema)));
      } catch (e) { result.errors.push(`schema of ${c.topic}: ${e}`); }
    }
    const status = channels.find((c) => c.topic.endsWith("tribo/controller_status"));
    if (status) client.subscribe(status.id);
  });
  const status = () => result.channels.find((c) => c.topic.endsWith("tribo/controller_status"));
  let done = false;  // frames still arriving after close() are not counted: OUT holds what was decoded by then
  client.on("message", ({ subscriptionId, data }) => {
    if (done) return;
    const m = readers.get(status()?.id)?.readMessage(new Uint8Array(data.buffer, data.byteOffset, data.byteLength));
    ++result.messages;
    let row = 0;
    for (const t of m.ticks) {
      for (let i = 0; i < t.axis_count; ++i) {
        const a = m.axes[row++];
        if (a.axis === 0) result.ticks[String(t.seq)] = a.c_hat;
      }
    }
  });
  await sleep(seconds * 1000);
  done = true;
  client.close();
}

async function bad() {
  await raw((s) => { s.write("this is not HTTP\r\n\r\n"); s.on("data", () => { result.bad_clients.garbage = "answered"; }); });
  await raw((s) => {
    s.write(handshake);
    s.once("data", () => s.write(Buffer.from([0x81, 0x05, 104, 101, 108, 108, 111])));  // "hello", unmasked
    s.on("close", () => { result.bad_clients.unmasked = "closed by the server"; });
  });
  await raw((s) => {
    s.write(handshake);
    s.once("data", () => {
      s.write(masked(JSON.stringify({ op: "subscribe", subscriptions: [{ id: 7, channelId: 999 }] })));
      s.write(masked("{not json"));
      s.write(masked(JSON.stringify({ op: "getParameters", parameterNames: [] })));
    });
    let text = "";
    s.on("data", (d) => { text += d.toString("latin1"); result.bad_clients.unknown_channel =
      text.includes("no channel 999") ? "refused with a status" : "no status yet"; });
  });
  await raw((s) => {  // subscribes to every channel, then never reads again
    s.write(handshake);
    s.once("data", () => {
      s.write(masked(JSON.stringify({ op: "subscribe", subscriptions: [1, 2, 3, 4, 5].map((c) => ({ id: c, channelId: c })) })));
      s.pause();
      result.bad_clients.never_reads = "subscribed, not reading";
    });
  });
  for (let i = 0; i < 20; ++i) {
    const ws = new WebSocket(url, ["foxglove.sdk.v1"]);
    await new Promise((r) => { ws.once("open", r); ws.once("error", r); });
    ws.close();
  }
  result.bad_clients.reconnects = 20;
}

await Promise.all([good(), bad()]);
await writeFile(out, JSON.stringify(result));
console.log(JSON.stringify({ server_info: result.server_info?.name, channels: result.channels.length,
                             messages: result.messages, ticks: Object.keys(result.ticks).length,
                             bad_clients: result.bad_clients, errors: result.errors }));
process.exit(Object.keys(result.ticks).length > 0 && result.errors.length === 0 ? 0 : 1);
