// Validate a .gltf/.glb with the Khronos glTF-Validator (npm gltf-validator) and print its JSON report.
// usage: node validate_gltf.mjs FILE [DIR_WITH_node_modules]   (default: <repo>/.ci)
import { createRequire } from "module";
import { readFileSync } from "fs";
import path from "path";
import { fileURLToPath } from "url";

const here = path.dirname(fileURLToPath(import.meta.url));
const file = process.argv[2];
const base = process.argv[3] || path.join(here, "..", "..", ".ci");
const require = createRequire(path.join(base, "package.json"));
const validator = require("gltf-validator");

const data = new Uint8Array(readFileSync(file));
const report = await validator.validateBytes(data, {
  uri: path.basename(file),
  maxIssues: 200,
  externalResourceFunction: (uri) =>
    new Promise((resolve, reject) => {
      try {
        resolve(new Uint8Array(readFileSync(path.join(path.dirname(file), decodeURIComponent(uri)))));
      } catch (e) {
        reject(e.toString());
      }
    }),
});
process.stdout.write(JSON.stringify(report));
