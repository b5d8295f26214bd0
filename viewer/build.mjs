// Builds the viewer into service/cleave/api/static/viewer (or the folder given as the first
// argument): `vendor.js` (three.js, its addons and Rapier, which change only with their
// pins), `viewer.js` (the app; it imports ./vendor.js at run time), `viewer.css` and
// `index.html`. Minified ES modules, byte-identical for the same sources and lock file
// (tests/viewer/test_bundle.py rebuilds into a temporary folder and compares).
import { copyFileSync, mkdirSync, readdirSync, rmSync } from "node:fs";
import { dirname, join, resolve } from "node:path";
import { fileURLToPath } from "node:url";
import * as esbuild from "esbuild";

const here = dirname(fileURLToPath(import.meta.url));
const out = resolve(process.argv[2] ?? join(here, "../service/cleave/api/static/viewer"));
const OUTPUTS = ["index.html", "vendor.js", "viewer.css", "viewer.js"];

// tsconfigRaw: esbuild ignores tsconfig.json (its `paths` point tsc at declarations).
const common = {
  absWorkingDir: here,
  bundle: true,
  format: "esm",
  platform: "browser",
  target: "es2022",
  minify: true,
  legalComments: "eof",
  charset: "utf8",
  logLevel: "warning",
};

/** The app reaches three.js and Rapier only through ./vendor.js (one copy of each). */
const vendorOnly = {
  name: "vendor-only",
  setup(build) {
    build.onResolve({ filter: /^\.\/vendor\.js$/ }, () => ({ path: "./vendor.js", external: true }));
    build.onResolve({ filter: /^(three|@dimforge\/)/ }, (args) => ({
      errors: [{ text: `import ${args.path} through ./vendor.js, not directly (${args.importer})` }],
    }));
  },
};

/** `cleave-client` is the TypeScript client's sources (tsc checks against its declarations). */
const client = {
  name: "cleave-client",
  setup(build) {
    build.onResolve({ filter: /^cleave-client$/ }, () => ({
      path: join(here, "../clients/typescript/src/index.ts"),
    }));
  },
};

mkdirSync(out, { recursive: true });
for (const name of readdirSync(out)) {
  if (!OUTPUTS.includes(name)) rmSync(join(out, name), { recursive: true, force: true });
}
await esbuild.build({ ...common, entryPoints: ["src/vendor.ts"], outfile: join(out, "vendor.js") });
await esbuild.build({
  ...common,
  entryPoints: ["src/main.ts"],
  outfile: join(out, "viewer.js"),
  // The TypeScript client reads files with node:fs only when given a path (never here).
  external: ["node:*"],
  plugins: [vendorOnly, client],
  tsconfigRaw: {},
});
copyFileSync(join(here, "src/index.html"), join(out, "index.html"));
