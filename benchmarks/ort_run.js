// Times ONNX Runtime (CPU, 2 intra-op threads) on the exported OFF-Net: warm-up + N rounds.
const ort = require('onnxruntime-node');
(async () => {
  const [model, rounds] = [process.argv[2], parseInt(process.argv[3] || '3')];
  const s = await ort.InferenceSession.create(model, { intraOpNumThreads: 2, interOpNumThreads: 1, executionProviders: ['cpu'] });
  const n = 3 * 704 * 1280;
  const rgb = new ort.Tensor('float32', Float32Array.from({ length: n }, () => Math.random()), [1, 3, 704, 1280]);
  const sn = new ort.Tensor('float32', Float32Array.from({ length: n }, () => Math.random() * 2 - 1), [1, 3, 704, 1280]);
  await s.run({ rgb, sn });
  const times = [];
  for (let i = 0; i < rounds; ++i) { const t0 = process.hrtime.bigint(); await s.run({ rgb, sn }); times.push(Number(process.hrtime.bigint() - t0) / 1e6); }
  times.sort((a, b) => a - b);
  console.log('median_ms=' + times[Math.floor(times.length / 2)].toFixed(1) + ' all=' + times.map(t => t.toFixed(0)).join(','));
})().catch(e => { console.error(e); process.exit(1); });
