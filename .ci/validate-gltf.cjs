// Validates .glb / .gltf files with the Khronos glTF validator (the npm
// package `gltf-validator`, a JS API): prints every issue and exits 1 when
// any file has an error. Usage: node validate-gltf.cjs VALIDATOR_DIR FILE...
"use strict";
const fs = require("fs");
const path = require("path");
const [dir, ...files] = process.argv.slice(2);
if (!dir || files.length === 0) {
  console.error("usage: node validate-gltf.cjs VALIDATOR_DIR FILE...");
  process.exit(2);
}
const validator = require(path.resolve(dir, "node_modules", "gltf-validator"));
const severity = ["error", "warning", "info", "hint"];
(async () => {
  let failed = false;
  for (const file of files) {
    const bytes = new Uint8Array(fs.readFileSync(file));
    const report = await validator.validateBytes(bytes, { maxIssues: 200 });
    const i = report.issues;
    console.log(
      `${file}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos, ${i.numHints} hints`
    );
    for (const m of i.messages) {
      console.log(`  ${severity[m.severity] || m.severity} ${m.code} ${m.pointer || ""}: ${m.message}`);
    }
    if (i.numErrors > 0) failed = true;
  }
  process.exit(failed ? 1 : 0);
})().catch((e) => {
  console.error(e);
  process.exit(1);
});
