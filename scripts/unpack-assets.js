#!/usr/bin/env node
// Decodes the base64 modules of the npm package @pmndrs/assets (CC0-1.0) into real files:
//   hdri/*.exr.js          -> OUT/hdri/NAME.exr   (lat-long EXR, 512x256)
//   models/{bunny,suzi}.glb.js -> OUT/models/NAME.glb, with their KHR_draco_mesh_compression
//                             geometry decoded by Google's draco3d (npm, Apache-2.0) into plain
//                             accessors, so that any glTF 2.0 reader (ours: tinygltf without Draco)
//                             can load them.
// Usage: node scripts/unpack-assets.js ASSETS_PACKAGE_DIR DRACO3D_PACKAGE_DIR OUT_DIR
// Run by scripts/setup; never at run time. Fails (exit 1, one line) on anything unexpected.
'use strict';

const fs = require('fs');
const path = require('path');

function fail(message) {
  process.stderr.write('unpack-assets: ' + message + '\n');
  process.exit(1);
}

// The bytes of a module `export default 'data:<mime>;base64,<payload>'`.
function decode_module(file) {
  const text = fs.readFileSync(file, 'utf8');
  const m = /^export default ['"]data:[^;]+;base64,([A-Za-z0-9+/=]+)['"]/.exec(text.trim());
  if (!m) fail(file + ': not a base64 data-URI module');
  return Buffer.from(m[1], 'base64');
}

function write_atomic(file, bytes) {
  const tmp = file + '.tmp';
  fs.writeFileSync(tmp, bytes);
  fs.renameSync(tmp, file);
}

function parse_glb(bytes, name) {
  if (bytes.length < 20 || bytes.readUInt32LE(0) !== 0x46546c67 || bytes.readUInt32LE(4) !== 2) {
    fail(name + ': not a glTF 2.0 binary');
  }
  const json_length = bytes.readUInt32LE(12);
  if (bytes.readUInt32LE(16) !== 0x4e4f534a) fail(name + ': first GLB chunk is not JSON');
  const json = JSON.parse(bytes.subarray(20, 20 + json_length).toString('utf8'));
  let offset = 20 + json_length;
  let bin = Buffer.alloc(0);
  if (offset + 8 <= bytes.length) {
    const bin_length = bytes.readUInt32LE(offset);
    if (bytes.readUInt32LE(offset + 4) !== 0x004e4942) fail(name + ': second GLB chunk is not BIN');
    bin = bytes.subarray(offset + 8, offset + 8 + bin_length);
  }
  return {json, bin};
}

function pad4(buffer, fill) {
  const pad = (4 - (buffer.length % 4)) % 4;
  return pad ? Buffer.concat([buffer, Buffer.alloc(pad, fill)]) : buffer;
}

function write_glb(json, bin) {
  const json_bytes = pad4(Buffer.from(JSON.stringify(json), 'utf8'), 0x20);
  const bin_bytes = pad4(bin, 0);
  const header = Buffer.alloc(12);
  header.writeUInt32LE(0x46546c67, 0);
  header.writeUInt32LE(2, 4);
  header.writeUInt32LE(12 + 8 + json_bytes.length + 8 + bin_bytes.length, 8);
  const chunk = (type, body) => {
    const h = Buffer.alloc(8);
    h.writeUInt32LE(body.length, 0);
    h.writeUInt32LE(type, 4);
    return Buffer.concat([h, body]);
  };
  return Buffer.concat([header, chunk(0x4e4f534a, json_bytes), chunk(0x004e4942, bin_bytes)]);
}

const kComponents = {SCALAR: 1, VEC2: 2, VEC3: 3, VEC4: 4};

// Replaces every Draco-compressed primitive by plain float attributes and uint32 indices in a new
// binary buffer. Only files whose every primitive is Draco-compressed and that hold no images are
// accepted (the two models of the package), so no other buffer view needs carrying over.
function undraco(draco, json, bin, name) {
  if ((json.images || []).length) fail(name + ': images are not supported by this unpacker');
  const chunks = [];
  let length = 0;
  const views = [];
  const accessors = [];
  const add_view = (bytes, target) => {
    const padded = pad4(Buffer.from(bytes.buffer, bytes.byteOffset, bytes.byteLength), 0);
    views.push({buffer: 0, byteOffset: length, byteLength: bytes.byteLength, target});
    chunks.push(padded);
    length += padded.length;
    return views.length - 1;
  };
  const decoder = new draco.Decoder();
  for (const mesh of json.meshes || []) {
    for (const primitive of mesh.primitives) {
      const ext = (primitive.extensions || {}).KHR_draco_mesh_compression;
      if (!ext) fail(name + ': a primitive is not Draco-compressed');
      const view = json.bufferViews[ext.bufferView];
      const data = bin.subarray(view.byteOffset || 0, (view.byteOffset || 0) + view.byteLength);
      const dmesh = new draco.Mesh();
      const status = decoder.DecodeArrayToMesh(data, data.length, dmesh);
      if (!status.ok()) fail(name + ': Draco decoding failed: ' + status.error_msg());
      const points = dmesh.num_points();
      const faces = dmesh.num_faces();
      {
        const bytes = faces * 3 * 4;
        const ptr = draco._malloc(bytes);
        decoder.GetTrianglesUInt32Array(dmesh, bytes, ptr);
        const indices = new Uint32Array(draco.HEAPU32.buffer, ptr, faces * 3).slice();
        draco._free(ptr);
        accessors.push({bufferView: add_view(indices, 34963), componentType: 5125, count: faces * 3, type: 'SCALAR'});
        primitive.indices = accessors.length - 1;
      }
      const attributes = {};
      for (const [semantic, unique_id] of Object.entries(ext.attributes)) {
        const original = json.accessors[primitive.attributes[semantic]];
        const components = kComponents[original.type];
        if (!components) fail(name + ': attribute ' + semantic + ' has type ' + original.type);
        const attribute = decoder.GetAttributeByUniqueId(dmesh, unique_id);
        const count = points * components;
        const ptr = draco._malloc(count * 4);
        decoder.GetAttributeDataArrayForAllPoints(dmesh, attribute, draco.DT_FLOAT32, count * 4, ptr);
        const values = new Float32Array(draco.HEAPF32.buffer, ptr, count).slice();
        draco._free(ptr);
        const accessor = {bufferView: add_view(values, 34962), componentType: 5126, count: points, type: original.type};
        if (semantic === 'POSITION') {
          const min = [Infinity, Infinity, Infinity];
          const max = [-Infinity, -Infinity, -Infinity];
          for (let i = 0; i < count; ++i) {
            min[i % 3] = Math.min(min[i % 3], values[i]);
            max[i % 3] = Math.max(max[i % 3], values[i]);
          }
          accessor.min = min;
          accessor.max = max;
        }
        accessors.push(accessor);
        attributes[semantic] = accessors.length - 1;
      }
      primitive.attributes = attributes;
      delete primitive.extensions.KHR_draco_mesh_compression;
      if (!Object.keys(primitive.extensions).length) delete primitive.extensions;
      draco.destroy(dmesh);
    }
  }
  draco.destroy(decoder);
  const strip = (list) => (list || []).filter((e) => e !== 'KHR_draco_mesh_compression');
  json.extensionsUsed = strip(json.extensionsUsed);
  json.extensionsRequired = strip(json.extensionsRequired);
  if (!json.extensionsUsed.length) delete json.extensionsUsed;
  if (!json.extensionsRequired.length) delete json.extensionsRequired;
  json.accessors = accessors;
  json.bufferViews = views;
  json.buffers = [{byteLength: length}];
  return write_glb(json, Buffer.concat(chunks));
}

async function main() {
  const [assets, draco_dir, out] = process.argv.slice(2);
  if (!out) fail('usage: unpack-assets.js ASSETS_PACKAGE_DIR DRACO3D_PACKAGE_DIR OUT_DIR');
  fs.mkdirSync(path.join(out, 'hdri'), {recursive: true});
  fs.mkdirSync(path.join(out, 'models'), {recursive: true});
  let hdris = 0;
  for (const file of fs.readdirSync(path.join(assets, 'hdri')).sort()) {
    if (!file.endsWith('.exr.js')) continue;
    const bytes = decode_module(path.join(assets, 'hdri', file));
    if (bytes.readUInt32LE(0) !== 20000630) fail(file + ': not an OpenEXR file');
    write_atomic(path.join(out, 'hdri', file.slice(0, -3)), bytes);
    ++hdris;
  }
  if (hdris === 0) fail(assets + '/hdri holds no .exr.js modules');
  const draco = await require(path.resolve(draco_dir, 'draco3d.js')).createDecoderModule({});
  for (const model of ['bunny', 'suzi']) {
    const name = model + '.glb';
    const {json, bin} = parse_glb(decode_module(path.join(assets, 'models', name + '.js')), name);
    write_atomic(path.join(out, 'models', name), undraco(draco, json, bin, name));
  }
  fs.copyFileSync(path.join(assets, 'LICENSE'), path.join(out, 'LICENSE-pmndrs-assets'));
  process.stdout.write('unpack-assets: ' + hdris + ' HDRIs and 2 models in ' + out + '\n');
}

main().catch((e) => fail(String(e && e.stack ? e.stack : e)));
