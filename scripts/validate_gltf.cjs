// The Khronos glTF Validator (npm gltf-validator) on each file given: prints its report's
// counts and every message at warning or error severity, and exits 1 when any file has an
// error or a warning. Usage: node scripts/validate_gltf.cjs FILE.glb|FILE.gltf ...
// Resolved from .cache/gltf-validator (scripts/setup.sh installs it there).
const fs = require("fs");
const path = require("path");
const validator = require(path.join(__dirname, "../.cache/gltf-validator/node_modules/gltf-validator"));

async function check(file) {
  const bytes = new Uint8Array(fs.readFileSync(file));
  const dir = path.dirname(file);
  const report = await validator.validateBytes(bytes, {
    uri: path.basename(file),
    maxIssues: 0,
    externalResourceFunction: (uri) =>
      new Promise((resolve, reject) => {
        fs.readFile(path.join(dir, decodeURIComponent(uri)), (err, data) => (err ? reject(err) : resolve(new Uint8Array(data))));
      }),
  });
  const i = report.issues;
  const info = report.info || {};
  console.log(`${file}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos, ${i.numHints} hints; ` +
    `${info.animationCount} animations, validator ${report.validatorVersion}`);
  for (const m of i.messages) {
    if (m.severity <= 1) console.log(`  ${m.severity === 0 ? "ERROR" : "WARNING"} ${m.code} at ${m.pointer}: ${m.message}`);
  }
  return i.numErrors + i.numWarnings;
}

(async () => {
  let bad = 0;
  for (const f of process.argv.slice(2)) bad += await check(f);
  process.exit(bad > 0 ? 1 : 0);
})().catch((e) => {
  console.error(e);
  process.exit(2);
});
