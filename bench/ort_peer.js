#!/usr/bin/env node
// ort_peer.js: one ONNX graph under ONNX Runtime (CPU), timed: the peer of bench/score_peer
// (the flow's scoring graph, flowclas_export) and bench/vit_forward (the ViT,
// bench/torch_vit_onnx.py) in bench/compare_ort.py. Prints one JSON line.
//
//   node bench/ort_peer.js --model=/tmp/cpu.onnx --input=/tmp/f.f32 --iters=5 \
//       [--threads=2] [--warmup=1] [--outputs_out=/tmp/ort] [--ort=DIR]
//
// Install ONNX Runtime (the npm package ships the CPU runtime for linux x64; its install script
// fetches optional GPU binaries from a host that may be unreachable, hence --ignore-scripts):
//
//   (cd bench && npm install --ignore-scripts onnxruntime-node)     # bench/node_modules
//
// --ort names the node_modules folder that holds onnxruntime-node (or the package folder
// itself); without it $FLOWCLAS_ORT_NODE_MODULES, then bench/node_modules, then
// ../ort/node_modules beside the repository, then Node's own resolution.
//
//   session  intraOpNumThreads --threads, interOpNumThreads 1, graphOptimizationLevel 'all',
//            executionMode 'sequential' (ONNX Runtime's defaults otherwise: its intra-op
//            threads spin between runs, as a user's session does)
//   input    the graph's one float input, its shape from the graph (fixed at export), its values
//            read from --input: raw float32 in C order, written by the native side
//   timing   --warmup untimed runs, then --iters timed session.run calls: median and minimum ms;
//            peak RSS = process.resourceUsage().maxRSS (KiB) / 1024
//   outputs  each output's sum (in double, in memory order) under "sums"; --outputs_out=PREFIX
//            also writes PREFIX.<output name>.f32 (raw float32) for compare_ort.py's difference
'use strict';
const fs = require('fs');
const path = require('path');

function parseFlags(argv) {
  const flags = {threads: '2', warmup: '1', iters: '5', model: '', input: '', outputs_out: '',
                 ort: ''};
  for (const arg of argv) {
    const m = /^--([a-z_]+)=(.*)$/.exec(arg);
    if (!m || !(m[1] in flags)) {
      throw new Error(`unknown argument ${arg} (flags: ${Object.keys(flags).join(', ')})`);
    }
    flags[m[1]] = m[2];
  }
  if (!flags.model || !flags.input) throw new Error('--model and --input are required');
  return flags;
}

// onnxruntime-node from the first place that has it (see the header).
function loadOrt(dir) {
  const root = path.dirname(__dirname);
  const candidates = dir ? [dir] : [process.env.FLOWCLAS_ORT_NODE_MODULES,
                                    path.join(__dirname, 'node_modules'),
                                    path.join(root, '..', 'ort', 'node_modules')];
  for (const c of candidates.filter(Boolean)) {
    for (const p of [path.join(c, 'onnxruntime-node'), c]) {
      if (fs.existsSync(path.join(p, 'package.json'))) return require(p);
    }
  }
  if (dir) throw new Error(`--ort=${dir}: no onnxruntime-node there`);
  try {
    return require('onnxruntime-node');
  } catch (e) {
    throw new Error('onnxruntime-node not found (tried ' + candidates.filter(Boolean).join(', ') +
                    '); install it: (cd bench && npm install --ignore-scripts onnxruntime-node)');
  }
}

function median(sorted) { return sorted[Math.floor(sorted.length / 2)]; }

async function main() {
  const flags = parseFlags(process.argv.slice(2));
  const ort = loadOrt(flags.ort);
  const threads = parseInt(flags.threads, 10);
  const session = await ort.InferenceSession.create(flags.model, {
    intraOpNumThreads: threads, interOpNumThreads: 1, graphOptimizationLevel: 'all',
    executionMode: 'sequential'});
  if (session.inputNames.length !== 1) {
    throw new Error(`${flags.model}: ${session.inputNames.length} inputs; one is supported`);
  }
  const meta = session.inputMetadata[0];
  const shape = meta.shape.map(Number);
  if (meta.type !== 'float32' || shape.some((d) => !(d > 0))) {
    throw new Error(`${flags.model}: input ${meta.name} is ${meta.type} [${meta.shape}], ` +
                    'not float32 of a fixed shape');
  }
  const bytes = fs.readFileSync(flags.input);
  const numel = shape.reduce((a, b) => a * b, 1);
  if (bytes.length !== 4 * numel) {
    throw new Error(`${flags.input}: ${bytes.length} bytes, the input [${shape}] needs ` +
                    `${4 * numel}`);
  }
  const data = new Float32Array(numel);
  Buffer.from(data.buffer).set(bytes);
  const feeds = {[meta.name]: new ort.Tensor('float32', data, shape)};

  const ms = [];
  let out;
  const warmup = parseInt(flags.warmup, 10);
  const iters = parseInt(flags.iters, 10);
  if (!(iters >= 1) || !(warmup >= 0)) throw new Error('--iters >= 1 and --warmup >= 0 needed');
  for (let i = 0; i < warmup + iters; ++i) {
    const t0 = process.hrtime.bigint();
    out = await session.run(feeds);
    const t = Number(process.hrtime.bigint() - t0) / 1e6;
    if (i >= warmup) ms.push(t);
  }
  ms.sort((a, b) => a - b);
  const sums = {};
  const shapes = {};
  for (const name of session.outputNames) {
    const v = out[name].data;
    let s = 0;
    for (let i = 0; i < v.length; ++i) s += v[i];
    sums[name] = s;
    shapes[name] = out[name].dims;
    if (flags.outputs_out) {
      fs.writeFileSync(`${flags.outputs_out}.${name}.f32`,
                       Buffer.from(v.buffer, v.byteOffset, v.byteLength));
    }
  }
  console.log(JSON.stringify({
    side: 'ort', model: flags.model, ort: ort.env.versions.node || ort.env.versions.common,
    threads, input: [meta.name, shape], outputs: shapes, ms: median(ms), min_ms: ms[0],
    peak_rss_mib: process.resourceUsage().maxRSS / 1024, sums}));
}

main().catch((e) => {
  console.error(`ort_peer.js: error: ${e.message}`);
  process.exit(1);
});
