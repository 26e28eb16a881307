// Runs the Khronos glTF-Validator on each file given and prints its report.
// Exit 1 if any file has an error or a warning. The one exception is what
// validator 2.0.0-dev.3.10 says of KTX2 images because it does not know
// KHR_texture_basisu: the extension is "unsupported" (an info), and each
// image whose mimeType is image/ktx2 is reported as an invalid mimeType,
// an unrecognised image format and an unused object. Those messages, on
// those images only, are listed but not counted.
const validator = require('gltf-validator');
const fs = require('fs');
const path = require('path');

const KTX2_CODES = new Set(['VALUE_NOT_IN_LIST', 'IMAGE_UNRECOGNIZED_FORMAT', 'UNUSED_OBJECT']);

function ktx2Images(bytes, name) {
  let text;
  if (name.toLowerCase().endsWith('.glb')) {
    const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
    const length = view.getUint32(12, true);
    text = new TextDecoder().decode(bytes.subarray(20, 20 + length));
  } else {
    text = new TextDecoder().decode(bytes);
  }
  const images = JSON.parse(text).images || [];
  return new Set(images.flatMap((image, i) => (image.mimeType === 'image/ktx2' ? [i] : [])));
}

function excused(message, ktx2) {
  if (message.code === 'UNSUPPORTED_EXTENSION') {
    return message.message.includes("'KHR_texture_basisu'");
  }
  const match = /^\/images\/(\d+)(\/mimeType)?$/.exec(message.pointer || '');
  return KTX2_CODES.has(message.code) && match !== null && ktx2.has(Number(match[1]));
}

(async () => {
  let failed = 0;
  for (const file of process.argv.slice(2)) {
    const bytes = new Uint8Array(fs.readFileSync(file));
    const report = await validator.validateBytes(bytes, {
      uri: file,
      maxIssues: 0,
      externalResourceFunction: (uri) =>
        new Promise((resolve, reject) => {
          try {
            resolve(new Uint8Array(fs.readFileSync(path.resolve(path.dirname(file), decodeURIComponent(uri)))));
          } catch (e) {
            reject(e.toString());
          }
        }),
    });
    const ktx2 = ktx2Images(bytes, file);
    const counted = report.issues.messages.filter((m) => m.severity <= 1 && !excused(m, ktx2));
    const errors = counted.filter((m) => m.severity === 0).length;
    const warnings = counted.length - errors;
    console.log(`${file}: ${errors} errors, ${warnings} warnings (validator ${report.validatorVersion})`);
    for (const m of report.issues.messages) {
      const note = excused(m, ktx2) ? ' [KTX2 image: KHR_texture_basisu unknown to this validator]' : '';
      console.log(`  ${['error', 'warning', 'info', 'hint'][m.severity]} ${m.code} ${m.pointer || ''}: ${m.message}${note}`);
    }
    if (counted.length > 0) failed++;
  }
  process.exit(failed ? 1 : 0);
})();
