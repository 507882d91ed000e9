// Times ONNX Runtime (CPU, 2 intra-op threads) on an exported model: warm-up + N rounds.
//   node ort_run.js MODEL.onnx ROUNDS HEIGHT WIDTH SECOND_CHANNELS
const ort = require('onnxruntime-node');
(async () => {
  const [model, rounds, h, w, c2] = [process.argv[2], parseInt(process.argv[3] || '3'), parseInt(process.argv[4] || '704'),
                                     parseInt(process.argv[5] || '1280'), parseInt(process.argv[6] || '3')];
  const s = await ort.InferenceSession.create(model, { intraOpNumThreads: 2, interOpNumThreads: 1, executionProviders: ['cpu'] });
  const rgb = new ort.Tensor('float32', Float32Array.from({ length: 3 * h * w }, () => Math.random()), [1, 3, h, w]);
  const second = new ort.Tensor('float32', Float32Array.from({ length: c2 * h * w }, () => Math.random() * 2 - 1), [1, c2, h, w]);
  const feeds = { [s.inputNames[0]]: rgb, [s.inputNames[1]]: second };
  await s.run(feeds);
  const times = [];
  for (let i = 0; i < rounds; ++i) { const t0 = process.hrtime.bigint(); await s.run(feeds); times.push(Number(process.hrtime.bigint() - t0) / 1e6); }
  times.sort((a, b) => a - b);
  console.log('median_ms=' + times[Math.floor(times.length / 2)].toFixed(1) + ' all=' + times.map(t => t.toFixed(0)).join(','));
})().catch(e => { console.error(e); process.exit(1); });
