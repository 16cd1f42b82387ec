// One study (proto/openapi.yaml, /api/v1/studies/{id}): its members with their progress,
// its tables filling in as members finish, the members' force-displacement curves
// overlaid, the verdicts, and downloads of the tables and the report.
import { api, streamUrl, wholeCurve } from './api.js';
import uPlot from './node_modules/uplot/dist/uPlot.esm.js';
import { UNITS } from './case-editor.js';

const COLOURS = ['#c0392b', '#2167c7', '#1e8449', '#8e44ad', '#d68910', '#17202a', '#16a085', '#7f8c8d'];
const TERMINAL = new Set(['succeeded', 'failed', 'cancelled', 'skipped', 'deleted']);
const escapeHtml = (s) => String(s ?? '').replace(/[&<>"]/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;' })[c]);

// What tells a member apart in a legend: the swept values, else its label.
function memberName(study, m) {
  if (Array.isArray(m.values) && study.axes) return study.axes.map((a, k) => `${a.path} = ${JSON.stringify(m.values[k])}`).join(', ');
  return m.label;
}

export class StudyView {
  constructor(root, id, { onStatus = () => {} } = {}) {
    this.root = root;
    this.id = id;
    this.onStatus = onStatus;
    this.study = null;
    this.curves = new Map(); // member index -> {x, y} (mm, N)
    this.source = null;
    this.plot = null;
    this.closed = false;
    this.refreshTimer = null;
  }

  el(name) {
    return this.root.querySelector(`[data-study="${name}"]`);
  }

  async open() {
    this.root.hidden = false;
    this.el('title').textContent = `Study ${this.id}`;
    this.el('meta').textContent = 'Loading…';
    this.el('cancel').onclick = () => this.cancel();
    this.el('downloads').onclick = (e) => {
      const b = e.target.closest('button[data-file]');
      if (b) this.download(b.dataset.file, b.dataset.name);
    };
    try {
      this.study = await api('GET', `/api/v1/studies/${this.id}`);
    } catch (e) {
      if (this.closed) return;
      if (!e.status) {
        this.el('meta').textContent = `Could not load the study: ${e.message}. Retrying…`;
        setTimeout(() => this.closed || this.open(), 1000);
      } else {
        this.el('meta').textContent = e.status === 404 ? 'No such study.' : `Could not load the study: ${e.message}`;
      }
      return;
    }
    if (this.closed) return;
    this.renderMembers();
    await this.refreshResults();
    this.follow();
  }

  close() {
    this.closed = true;
    this.source?.close();
    clearTimeout(this.refreshTimer);
    this.plot?.destroy();
    this.root.hidden = true;
  }

  // The study's stream: the whole study first (also after a reconnect), then member changes.
  async follow() {
    let url;
    try {
      url = await streamUrl(`/api/v1/studies/${this.id}/events`);
    } catch {
      this.onStatus('reconnecting');
      setTimeout(() => this.closed || this.follow(), 1000);
      return;
    }
    if (this.closed) return;
    this.source = new EventSource(url);
    this.source.onopen = () => this.onStatus('live');
    this.source.onerror = () => {
      if (this.closed) return;
      if (this.finished()) {
        this.source.close();
        this.onStatus('closed');
        return;
      }
      this.onStatus('reconnecting');
      // The browser's own retry would present the spent ticket again: reopen with a new one.
      this.source.close();
      setTimeout(() => this.closed || this.follow(), 1000);
    };
    this.source.addEventListener('study', (e) => {
      const d = JSON.parse(e.data);
      if (d.members) this.study = d;
      else Object.assign(this.study, d);
      this.renderMembers();
      this.scheduleRefresh();
    });
    this.source.addEventListener('member', (e) => {
      const d = JSON.parse(e.data);
      const m = this.study.members[d.member];
      if (!m) return;
      if (d.job_id) m.job_id = d.job_id;
      if (d.state) m.state = d.state;
      if (typeof d.fraction === 'number') m.fraction = d.fraction;
      if (d.analysed) m.analysed = true;
      if (m.state === 'succeeded') m.fraction = 1;
      this.renderMembers();
      if (d.analysed || TERMINAL.has(d.state)) this.scheduleRefresh();
    });
    this.source.addEventListener('end', (e) => {
      this.source.close();
      this.scheduleRefresh();
      if (JSON.parse(e.data).reason === 'study finished') {
        this.onStatus('closed');
        return this.reload();
      }
      // The server is going away (a restart): follow again once it is back.
      this.onStatus('reconnecting');
      setTimeout(() => this.closed || this.follow(), 1000);
    });
  }

  // The study as the server has it now, once its stream has ended.
  async reload() {
    try {
      this.study = await api('GET', `/api/v1/studies/${this.id}`);
      this.renderMembers();
    } catch {
      if (!this.closed) setTimeout(() => this.reload(), 1000);
    }
  }

  finished() {
    return ['succeeded', 'failed', 'cancelled'].includes(this.study?.state);
  }

  scheduleRefresh() {
    clearTimeout(this.refreshTimer);
    this.refreshTimer = setTimeout(() => this.refreshResults(), 150);
  }

  renderMembers() {
    const s = this.study;
    const counts = Object.entries(s.counts ?? {}).map(([k, v]) => `${v} ${k}`).join(', ');
    this.el('meta').textContent = `${s.kind} by ${s.owner} · ${s.state} · ${counts}`;
    this.root.dataset.state = s.state;
    this.el('bar').style.width = `${Math.round(100 * (s.progress ?? 0))}%`;
    this.el('bar-text').textContent = `${Math.round(100 * (s.progress ?? 0))}%`;
    this.el('cancel').hidden = this.finished();
    this.el('members').innerHTML = s.members
      .map(
        (m) => `<tr data-member="${m.index}" data-state="${m.state}">
          <td>${m.index}</td><td>${escapeHtml(memberName(s, m))}</td><td>${escapeHtml(m.role)}</td>
          <td>${m.job_id ? `<a href="#job=${m.job_id}">${m.job_id}</a>` : '–'}</td>
          <td class="state-${escapeHtml(m.state)}">${escapeHtml(m.state)}</td>
          <td class="progress-col"><div class="bar"><div class="bar-fill" style="width:${Math.round(100 * (m.fraction ?? 0))}%"></div></div></td></tr>`,
      )
      .join('');
  }

  async refreshResults() {
    if (this.closed) return;
    try {
      const [tables, verdicts] = await Promise.all([
        api('GET', `/api/v1/studies/${this.id}/tables`),
        api('GET', `/api/v1/studies/${this.id}/verdicts`),
      ]);
      this.renderTables(tables.items);
      this.renderVerdicts(verdicts.items);
      await this.loadCurves();
    } catch (e) {
      if (!this.closed && !e.status) this.scheduleRefresh(); // the server is restarting
    }
  }

  renderTables(items) {
    this.el('tables').innerHTML = items
      .map((t) => {
        // A swept parameter's column is its pointer (/material/E): give it the case's unit.
        const head = t.columns.map((c) => `<th>${escapeHtml(c)}${c.startsWith('/') && UNITS[c.slice(c.lastIndexOf('/') + 1)] ? ` <span class="unit">(${UNITS[c.slice(c.lastIndexOf('/') + 1)]})</span>` : ''}</th>`).join('');
        const rows = t.rows.map((r) => `<tr>${r.map((v) => `<td>${escapeHtml(typeof v === 'number' ? Number(v.toPrecision(6)) : v ?? 'n/a')}</td>`).join('')}</tr>`).join('');
        const pending = t.pending.map((k) => `<tr class="pending"><td colspan="${t.columns.length}">${escapeHtml(k)}: pending</td></tr>`).join('');
        return `<div class="study-table" data-table="${escapeHtml(t.name)}" data-rows="${t.rows.length}" data-pending="${t.pending.length}">
          <h4>${escapeHtml(t.name)} <span class="hint">${t.rows.length} finished, ${t.pending.length} pending</span></h4>
          <div class="table-scroll"><table class="jobs"><thead><tr>${head}</tr></thead><tbody>${rows}${pending}</tbody></table></div></div>`;
      })
      .join('');
    this.el('downloads').innerHTML =
      items.map((t) => `<button data-file="/api/v1/studies/${this.id}/tables/${encodeURIComponent(t.name)}?format=csv" data-name="${escapeHtml(t.name)}.csv">${escapeHtml(t.name)} (CSV)</button>`).join('') +
      `<button data-file="/api/v1/studies/${this.id}/report" data-name="study-${this.id}-report.md">Report (markdown)</button>`;
  }

  renderVerdicts(items) {
    const shown = items.filter((v) => v.variants.some((c) => c.shown));
    this.el('verdicts').innerHTML = shown.length
      ? shown
          .map((v) => `<li><strong>${escapeHtml(v.conclusion)}</strong>: ${v.variants
            .map((c) => (c.shown ? `${escapeHtml(c.variant)} ${escapeHtml(c.shown)} — ${c.holds ? 'reproduced' + escapeHtml(c.note) : '<em>not reproduced</em>'}` : `${escapeHtml(c.variant)} not run yet`))
            .join('; ')}</li>`)
          .join('')
      : '<li class="hint">None yet (a sweep has none; a reproduction shows them as its cases finish).</li>';
  }

  // Each finished member's curve, first observable, once.
  async loadCurves() {
    const todo = this.study.members.filter((m) => m.state === 'succeeded' && m.job_id && !this.curves.has(m.index));
    for (const m of todo) {
      const c = await wholeCurve(m.job_id);
      const x = c.points.map((p) => (p.displacement_m[0] ?? NaN) * 1e3);
      const y = c.points.map((p) => p.force_N[0] ?? NaN);
      // Loads pushing in -u are drawn as -u, -F so every curve rises.
      const s = x.length && x[x.length - 1] < 0 ? -1 : 1;
      this.curves.set(m.index, { x: x.map((v) => s * v), y: y.map((v) => s * v) });
    }
    if (todo.length || !this.plot) this.drawCurves();
  }

  drawCurves() {
    const container = this.el('curves');
    container.dataset.series = String(this.curves.size);
    this.plot?.destroy();
    this.plot = null;
    container.innerHTML = '';
    if (!this.curves.size) {
      container.innerHTML = '<p class="hint">Curves appear here as members finish.</p>';
      return;
    }
    const indices = [...this.curves.keys()].sort((a, b) => a - b);
    const data = uPlot.join(indices.map((k) => [this.curves.get(k).x, this.curves.get(k).y]));
    const opts = {
      width: Math.max(280, container.clientWidth || 600),
      height: 320,
      scales: { x: { time: false } },
      axes: [
        { label: 'displacement (mm)', stroke: '#333', grid: { stroke: '#e5e5e5' } },
        { label: 'force (N)', stroke: '#333', grid: { stroke: '#e5e5e5' }, size: 70 },
      ],
      series: [
        { label: 'u (mm)' },
        ...indices.map((k, n) => ({
          label: `#${k} ${memberName(this.study, this.study.members[k])}`,
          stroke: COLOURS[n % COLOURS.length],
          width: 2,
          spanGaps: true,
          points: { show: false },
        })),
      ],
    };
    this.plot = new uPlot(opts, data, container);
  }

  // The members' new states arrive on the stream (an answer read later could be older).
  async cancel() {
    try {
      await api('POST', `/api/v1/studies/${this.id}/cancel`);
    } catch (e) {
      this.el('meta').textContent = `Could not cancel: ${e.message}`;
    }
  }

  async download(path, name) {
    const r = await api('GET', path, { as: 'blob' });
    const a = document.createElement('a');
    a.href = URL.createObjectURL(r.blob);
    a.download = name;
    a.click();
    setTimeout(() => URL.revokeObjectURL(a.href), 5000);
  }
}
