// Validate one GLB/glTF file with the Khronos glTF-Validator; prints the JSON report.
// Usage: node validate.mjs FILE   (exit 0 when the report has no errors, else 1)
import { readFile } from "node:fs/promises";
import validator from "gltf-validator";

const path = process.argv[2];
const data = new Uint8Array(await readFile(path));
const report = await validator.validateBytes(data, { maxIssues: 200 });
process.stdout.write(JSON.stringify(report));
process.exit(report.issues.numErrors === 0 ? 0 : 1);
