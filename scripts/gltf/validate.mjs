// Validates glTF/GLB files with the Khronos glTF validator and prints one JSON report per file:
//   node scripts/gltf/validate.mjs FILE...   (exit status 1 if any file has errors)
import { readFile } from "node:fs/promises";
import { createRequire } from "node:module";

// Installed by scripts/bootstrap/npm.sh into .deps/npm (pinned by scripts/gltf/package-lock.json).
const require = createRequire(new URL("../../.deps/npm/package.json", import.meta.url));
const validator = require("gltf-validator");

let failed = false;
for (const file of process.argv.slice(2)) {
  const report = await validator.validateBytes(new Uint8Array(await readFile(file)), { uri: file, maxIssues: 100 });
  const { numErrors, numWarnings, numInfos } = report.issues;
  const info = report.info || {};
  console.log(JSON.stringify({ file, numErrors, numWarnings, numInfos, info, messages: report.issues.messages }));
  if (numErrors > 0) failed = true;
}
process.exit(failed ? 1 : 0);
