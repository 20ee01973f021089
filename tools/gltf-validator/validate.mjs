// Validates glTF 2.0 files with the Khronos glTF-Validator (npm package `gltf-validator`).
//
// Usage: node validate.mjs [--json] FILE...
//
// For each file it prints the numbers of errors, warnings, infos and hints, and the message of
// every error and warning. With --json it prints one JSON document instead (per-file counts and
// messages, and the totals), for programs such as `cargo xtask check-gltf`.
// Exit status: 0 when no file has an error or a warning, 1 when one has, 2 when the command line
// is wrong or a file cannot be read or is not glTF at all.

import { readFile } from "node:fs/promises";
import path from "node:path";
import validator from "gltf-validator";

const SEVERITY_NAMES = ["error", "warning", "info", "hint"];

function usage() {
  process.stderr.write("usage: node validate.mjs [--json] FILE...\n");
  process.exit(2);
}

// External resources (a .gltf's separate .bin or images) are loaded relative to the file.
function externalResourceLoader(file) {
  return (uri) => readFile(path.resolve(path.dirname(file), decodeURIComponent(uri)));
}

async function validateFile(file) {
  const bytes = new Uint8Array(await readFile(file));
  const report = await validator.validateBytes(bytes, {
    uri: path.basename(file),
    maxIssues: 0,
    writeTimestamp: false,
    externalResourceFunction: externalResourceLoader(file),
  });
  const issues = report.issues;
  return {
    path: file,
    errors: issues.numErrors,
    warnings: issues.numWarnings,
    infos: issues.numInfos,
    hints: issues.numHints,
    messages: issues.messages
      .filter((m) => m.severity <= 1)
      .map((m) => ({
        severity: SEVERITY_NAMES[m.severity] ?? String(m.severity),
        code: m.code,
        pointer: m.pointer ?? m.offset ?? null,
        message: m.message,
      })),
  };
}

async function main() {
  const args = process.argv.slice(2);
  const json = args[0] === "--json";
  const files = json ? args.slice(1) : args;
  if (files.length === 0 || files.some((f) => f.startsWith("--"))) usage();

  const results = [];
  for (const file of files) {
    try {
      results.push(await validateFile(file));
    } catch (error) {
      process.stderr.write(`${file}: cannot be validated: ${error}\n`);
      process.exit(2);
    }
  }

  const totals = { files: results.length, errors: 0, warnings: 0, infos: 0, hints: 0 };
  for (const r of results) {
    totals.errors += r.errors;
    totals.warnings += r.warnings;
    totals.infos += r.infos;
    totals.hints += r.hints;
  }

  if (json) {
    process.stdout.write(JSON.stringify({ validator: validator.version(), files: results, totals }) + "\n");
  } else {
    for (const r of results) {
      process.stdout.write(
        `${r.path}: ${r.errors} errors, ${r.warnings} warnings, ${r.infos} infos, ${r.hints} hints\n`,
      );
      for (const m of r.messages) {
        const where = m.pointer === null ? "" : ` at ${m.pointer}`;
        process.stdout.write(`  ${m.severity} ${m.code}${where}: ${m.message}\n`);
      }
    }
    process.stdout.write(
      `glTF-Validator ${validator.version()}: ${totals.files} files, ${totals.errors} errors, ` +
        `${totals.warnings} warnings, ${totals.infos} infos, ${totals.hints} hints\n`,
    );
  }
  process.exit(totals.errors + totals.warnings > 0 ? 1 : 0);
}

main();
