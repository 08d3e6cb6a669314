// Runs a TF.js graph model from local files on TF.js's pure-JS cpu backend and writes the
// requested tensors as raw float32, for tools/tfjs_reference.py to compare the torch port with.
//
//   node run.mjs JOB.json
//
// JOB.json: {"model": "path/model.json",
//            "inputs": [{"name": "input_1", "file": "in.f32", "shape": [1, 3, 416, 416]}],
//            "outputs": ["Identity", "node:1"], "out_dir": "dir"}
// Writes out_dir/<k>.f32 for the k-th output and out_dir/outputs.json ([{name, shape, dtype}]).
import fs from 'node:fs';
import path from 'node:path';
import * as tf from '@tensorflow/tfjs';

const job = JSON.parse(fs.readFileSync(process.argv[2], 'utf8'));
await tf.setBackend('cpu');

// The model's weights are its manifest's groups' shards, concatenated in order: a custom io
// handler hands TF.js the topology and that one buffer, so nothing is fetched.
const modelJson = JSON.parse(fs.readFileSync(job.model, 'utf8'));
const folder = path.dirname(job.model);
const weightSpecs = [];
const shards = [];
for (const group of modelJson.weightsManifest) {
  weightSpecs.push(...group.weights);
  for (const p of group.paths) shards.push(fs.readFileSync(path.join(folder, p)));
}
const all = Buffer.concat(shards);
const handler = {
  load: async () => ({
    modelTopology: modelJson.modelTopology,
    weightSpecs,
    weightData: all.buffer.slice(all.byteOffset, all.byteOffset + all.byteLength),
    format: modelJson.format,
    generatedBy: modelJson.generatedBy,
    convertedBy: modelJson.convertedBy,
    signature: modelJson.signature,
    userDefinedMetadata: modelJson.userDefinedMetadata,
  }),
};
const model = await tf.loadGraphModel(handler);

const feeds = {};
for (const input of job.inputs) {
  const raw = fs.readFileSync(input.file);
  const values = new Float32Array(raw.buffer.slice(raw.byteOffset, raw.byteOffset + raw.byteLength));
  feeds[input.name] = tf.tensor(values, input.shape, 'float32');
}
let outs = model.execute(feeds, job.outputs);
if (!Array.isArray(outs)) outs = [outs];

fs.mkdirSync(job.out_dir, { recursive: true });
const written = [];
for (let k = 0; k < outs.length; k++) {
  const t = outs[k];
  const values = Float32Array.from(await t.data());  // an int32 tensor cast to float32 may still hold an Int32Array
  fs.writeFileSync(path.join(job.out_dir, `${k}.f32`), Buffer.from(values.buffer, values.byteOffset, values.byteLength));
  written.push({ name: job.outputs[k], shape: t.shape, dtype: t.dtype });
}
fs.writeFileSync(path.join(job.out_dir, 'outputs.json'), JSON.stringify(written));
console.log(`tfjs ${tf.version.tfjs} (${tf.getBackend()}): ${written.length} outputs of ${job.model}`);
