// A client of the Foxglove WebSocket protocol, the npm @foxglove/ws-protocol FoxgloveClient (what Foxglove's own
// apps are built on), over the ws package: subscribes to every channel the server advertises and writes a JSON
// line per advertisement ({advertise, encoding, schemaName, schemaEncoding, schema}) and per message ({topic,
// logTime [ns], data: base64}) of the first PER_TOPIC messages of each channel; exits when each topic of WAIT
// (comma-separated TOPIC=COUNT) has COUNT of them, or with status 3 after TIMEOUT_MS.
// Usage: node foxglove_client.js URL PER_TOPIC TIMEOUT_MS WAIT
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const WebSocket = require("ws");

const [url, perTopic, timeoutMs] = [process.argv[2], Number(process.argv[3]), Number(process.argv[4])];
const wait = process.argv[5].split(",").map((item) => item.split("="));
// foxglove-sdk servers speak the protocol as "foxglove.sdk.v1" (FoxgloveClient's own default name is the
// older "foxglove.websocket.v1", which they refuse)
const client = new FoxgloveClient({ ws: new WebSocket(url, ["foxglove.sdk.v1"]) });
const channels = new Map();
const counts = new Map();
const done = () => wait.every(([topic, count]) => (counts.get(topic) || 0) >= Number(count));

client.on("advertise", (list) => {
  for (const channel of list) {
    channels.set(client.subscribe(channel.id), channel);
    counts.set(channel.topic, 0);
    process.stdout.write(JSON.stringify({ advertise: channel.topic, encoding: channel.encoding,
      schemaName: channel.schemaName, schemaEncoding: channel.schemaEncoding, schema: channel.schema }) + "\n");
  }
});
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const channel = channels.get(subscriptionId);
  const n = counts.get(channel.topic);
  if (n >= perTopic) return;
  counts.set(channel.topic, n + 1);
  const bytes = Buffer.from(data.buffer, data.byteOffset, data.byteLength);
  process.stdout.write(JSON.stringify({ topic: channel.topic, logTime: timestamp.toString(),
    data: bytes.toString("base64") }) + "\n");
  if (done()) {
    client.close();
    process.stdout.write("", () => process.exit(0));  // a pipe is written asynchronously: exit once it is flushed
  }
});
client.on("error", (error) => process.stderr.write(`${error}\n`));
setTimeout(() => { client.close(); process.stdout.write("", () => process.exit(3)); }, timeoutMs);
