// Copies the study's case files from proto/cases into web/presets/ and writes
// web/presets/index.json, so the page (served from web/ only) can offer them.
// proto/ is the single source of truth: run again after a case changes
// (`npm run sync-proto`; `npm ci` runs it as postinstall).
import { readdirSync, readFileSync, writeFileSync, mkdirSync, rmSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const web = join(dirname(fileURLToPath(import.meta.url)), '..');
const cases = join(web, '..', 'proto', 'cases');
const out = join(web, 'presets');

rmSync(out, { recursive: true, force: true });
mkdirSync(out, { recursive: true });

const index = [];
for (const file of readdirSync(cases).filter((f) => f.endsWith('.json')).sort()) {
  const text = readFileSync(join(cases, file), 'utf8');
  const doc = JSON.parse(text); // a broken case file should stop the install, not ship
  writeFileSync(join(out, file), text);
  index.push({
    file,
    name: doc.name,
    description: doc.description ?? '',
    shape: doc.geometry?.shape ?? '',
    solver: doc.solver?.type ?? '',
    stages: (doc.stages ?? []).map((s) => s.name),
  });
}
// Small first: the quick demo case leads the list.
index.sort((a, b) => (a.name === 'smoke' ? -1 : b.name === 'smoke' ? 1 : a.name.localeCompare(b.name)));
writeFileSync(join(out, 'index.json'), JSON.stringify({ source: 'proto/cases', presets: index }, null, 2) + '\n');
console.log(`peridyn-web: ${index.length} presets from proto/cases -> web/presets/`);
