// Validation-only runner for tests/test_panel_ranges.py: the browser engine's scenario rules
// (scenarioFromDict, then formationFromScenario) on each case, without simulating.
//
//   node tests/js_validate_runner.mjs CASES.json OUT.json
//
// CASES.json is a list of {id, spec}; OUT.json gets [{id, ok, message}].

import fs from "node:fs";
import { scenarioFromDict, formationFromScenario } from "../book/_static/live/engine/index.mjs";

const [, , input, output] = process.argv;
const cases = JSON.parse(fs.readFileSync(input, "utf8"));
const out = cases.map(({ id, spec }) => {
  try {
    formationFromScenario(scenarioFromDict(spec));
    return { id, ok: true, message: "" };
  } catch (exc) {
    return { id, ok: false, message: String(exc && exc.message || exc) };
  }
});
fs.writeFileSync(output, JSON.stringify(out));
