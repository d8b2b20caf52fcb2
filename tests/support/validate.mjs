// Runs the Khronos glTF validator on one .glb and prints its report's issue counts and
// messages as JSON on stdout. Exit 0 when the report has no errors, 1 otherwise.
import { readFileSync } from 'node:fs';
import validator from 'gltf-validator';

const path = process.argv[2];
if (!path) {
  console.error('usage: node validate.mjs FILE.glb');
  process.exit(2);
}
const bytes = new Uint8Array(readFileSync(path));
const report = await validator.validateBytes(bytes, { maxIssues: 100 });
const out = {
  errors: report.issues.numErrors,
  warnings: report.issues.numWarnings,
  infos: report.issues.numInfos,
  messages: report.issues.messages.map((m) => `${m.severity} ${m.code} ${m.pointer ?? ''}: ${m.message}`),
};
console.log(JSON.stringify(out, null, 1));
process.exit(report.issues.numErrors === 0 ? 0 : 1);
