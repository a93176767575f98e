// Decodes swba's MAVLink packets with node-mavlink (an independent, maintained
// implementation) and checks every field against what swba says it published.
//   node mavlink_decode.cjs NODE_PREFIX CAPTURE_DIR
// NODE_PREFIX holds node_modules/node-mavlink (tools/install_deps.sh node); CAPTURE_DIR
// holds packets.bin and published.csv (swba_mavlink_capture). Exit 0: all matched.
'use strict';
const fs = require('fs');
const path = require('path');
const { Readable } = require('stream');

const [prefixArg, dir] = process.argv.slice(2);
const prefix = path.resolve(prefixArg);
const mav = require(path.join(prefix, 'node_modules', 'node-mavlink'));
const { MavLinkPacketSplitter, MavLinkPacketParser, common } = mav;

function fail(msg) {
  console.error('mavlink_decode: FAIL: ' + msg);
  process.exit(1);
}

function readPackets(file) {
  const buf = fs.readFileSync(file);
  const out = [];
  for (let o = 0; o + 2 <= buf.length;) {
    const n = buf.readUInt16LE(o);
    out.push(buf.subarray(o + 2, o + 2 + n));
    o += 2 + n;
  }
  return out;
}

function readCsv(file) {
  const lines = fs.readFileSync(file, 'utf8').trim().split('\n');
  const head = lines[0].split(',');
  return lines.slice(1).map((l) => {
    const v = l.split(',');
    const row = {};
    head.forEach((h, i) => { row[h] = v[i]; });
    return row;
  });
}

// Packets through the splitter (framing + CRC with the decoder's own CRC_EXTRA table) and
// the parser; resolves with the packets and the CRC errors seen.
function decode(buffers) {
  return new Promise((resolve, reject) => {
    const crcErrors = [];
    const packets = [];
    Readable.from(buffers.map((b) => Buffer.from(b)))
      .pipe(new MavLinkPacketSplitter({}, { onCrcError: (b) => crcErrors.push(b) }))
      .pipe(new MavLinkPacketParser())
      .on('data', (p) => packets.push(p))
      .on('end', () => resolve({ packets, crcErrors }))
      .on('error', reject);
  });
}

function sameFloat(expected, got) {
  if (expected === 'nan') return Number.isNaN(got);
  return Math.fround(parseFloat(expected)) === got;
}

async function main() {
  const raw = readPackets(path.join(dir, 'packets.bin'));
  const rows = readCsv(path.join(dir, 'published.csv'));
  if (raw.length === 0) fail('no packets captured');
  if (raw.length !== rows.length) fail(`${raw.length} packets but ${rows.length} published rows`);
  const { packets, crcErrors } = await decode(raw);
  if (crcErrors.length !== 0) fail(`${crcErrors.length} CRC errors on swba's packets`);
  if (packets.length !== rows.length) fail(`decoded ${packets.length} of ${rows.length}`);
  let truncated = 0, withCov = 0, degraded = 0, resets = 0;
  packets.forEach((p, k) => {
    const r = rows[k];
    const where = `packet ${k}`;
    const h = p.header;
    if (h.magic !== 0xfd) fail(`${where}: not MAVLink 2 (magic ${h.magic})`);
    if (h.msgid !== common.Odometry.MSG_ID) fail(`${where}: msgid ${h.msgid}`);
    if (h.seq !== Number(r.seq) || h.sysid !== Number(r.sysid) || h.compid !== Number(r.compid)) {
      fail(`${where}: header seq/sysid/compid ${h.seq}/${h.sysid}/${h.compid}, published ${r.seq}/${r.sysid}/${r.compid}`);
    }
    if (h.payloadLength < common.Odometry.PAYLOAD_LENGTH) ++truncated;
    const d = p.protocol.data(p.payload, common.Odometry);
    if (d.timeUsec !== BigInt(r.time_usec)) fail(`${where}: time_usec ${d.timeUsec} != ${r.time_usec}`);
    const floats = [['x', d.x], ['y', d.y], ['z', d.z], ['q0', d.q[0]], ['q1', d.q[1]], ['q2', d.q[2]],
      ['q3', d.q[3]], ['vx', d.vx], ['vy', d.vy], ['vz', d.vz], ['rollspeed', d.rollspeed],
      ['pitchspeed', d.pitchspeed], ['yawspeed', d.yawspeed]];
    for (let i = 0; i < 21; ++i) floats.push([`pc${i}`, d.poseCovariance[i]]);
    for (let i = 0; i < 21; ++i) floats.push([`vc${i}`, d.velocityCovariance[i]]);
    for (const [name, got] of floats) {
      if (!sameFloat(r[name], got)) fail(`${where}: ${name} decoded ${got}, published ${r[name]}`);
    }
    const ints = [['frame_id', d.frameId], ['child_frame_id', d.childFrameId], ['reset_counter', d.resetCounter],
      ['estimator_type', d.estimatorType], ['quality', d.quality]];
    for (const [name, got] of ints) {
      if (Number(r[name]) !== Number(got)) fail(`${where}: ${name} decoded ${got}, published ${r[name]}`);
    }
    if (!Number.isNaN(d.poseCovariance[0])) ++withCov;
    if (d.quality === -1) ++degraded;
    if (d.resetCounter > resets) resets = d.resetCounter;
  });
  // A flipped payload byte, and a flipped checksum byte: the CRC rejects both, and a
  // clean copy of the same packet still decodes.
  const good = Buffer.from(raw[raw.length - 1]);
  const flipped = Buffer.from(good);
  flipped[10 + 12] ^= 0x40;
  const flippedCrc = Buffer.from(good);
  flippedCrc[flippedCrc.length - 1] ^= 0x01;
  for (const [name, bad] of [['payload', flipped], ['checksum', flippedCrc]]) {
    const res = await decode([bad]);
    if (res.packets.length !== 0 || res.crcErrors.length !== 1) {
      fail(`a flipped ${name} byte was not rejected (${res.packets.length} decoded, ${res.crcErrors.length} CRC errors)`);
    }
  }
  const control = await decode([good]);
  if (control.packets.length !== 1) fail('the unflipped packet did not decode');
  const version = require(path.join(prefix, 'node_modules', 'node-mavlink', 'package.json')).version;
  console.log(`mavlink_decode: node-mavlink ${version}: ${packets.length} ODOMETRY packets decoded, every field ` +
    `matches (${truncated} truncated payloads, ${withCov} with covariance, ${degraded} degraded, ` +
    `reset_counter up to ${resets}); flipped payload and checksum bytes rejected by the CRC`);
  if (withCov === 0 || degraded === 0 || resets === 0) fail('the capture lacks covariances, degraded poses or resets');
}

main().catch((e) => fail(e.stack || String(e)));
