// A time-series plot of the last `windowS` seconds on a canvas. Rows are [t_s, values] with
// null where a value was stale or bad: those show as gaps, never as data.

function niceStep(span) {
  const raw = span / 4;
  const mag = 10 ** Math.floor(Math.log10(raw));
  for (const m of [1, 2, 2.5, 5, 10]) if (m * mag >= raw) return m * mag;
  return 10 * mag;
}

export class TimePlot {
  constructor(canvas, { windowS = 30, minSpan = 1, floorZero = false } = {}) {
    this.canvas = canvas;
    this.windowS = windowS;
    this.minSpan = minSpan;
    this.floorZero = floorZero;
  }

  // series: [{label, color, get: (values) => number | null}]
  draw(rows, series, tNow, note = '') {
    const canvas = this.canvas;
    const dpr = window.devicePixelRatio || 1;
    const w = canvas.clientWidth || canvas.width;
    const h = canvas.clientHeight || canvas.height;
    if (canvas.width !== Math.round(w * dpr)) {
      canvas.width = Math.round(w * dpr);
      canvas.height = Math.round(h * dpr);
    }
    const ctx = canvas.getContext('2d');
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, w, h);
    const left = 44; const right = 8; const top = 8; const bottom = 20;
    const pw = w - left - right; const ph = h - top - bottom;
    const t0 = tNow - this.windowS;
    let lo = Infinity; let hi = -Infinity;
    for (const [t, values] of rows) {
      if (t < t0) continue;
      for (const s of series) {
        const v = s.get(values);
        if (v === null || v === undefined) continue;
        lo = Math.min(lo, v); hi = Math.max(hi, v);
      }
    }
    if (!Number.isFinite(lo)) { lo = 0; hi = this.minSpan; }
    if (this.floorZero) lo = Math.min(0, lo);
    if (hi - lo < this.minSpan) {
      const mid = (hi + lo) / 2;
      lo = this.floorZero ? Math.max(0, mid - this.minSpan / 2) : mid - this.minSpan / 2;
      hi = lo + this.minSpan;
    }
    const step = niceStep(hi - lo);
    lo = Math.floor(lo / step) * step;
    hi = Math.ceil(hi / step) * step;
    const X = (t) => left + ((t - t0) / this.windowS) * pw;
    const Y = (v) => top + (1 - (v - lo) / (hi - lo)) * ph;

    ctx.font = '11px "DejaVu Sans", sans-serif';
    ctx.strokeStyle = '#e5e7eb';
    ctx.fillStyle = '#6b7280';
    ctx.lineWidth = 1;
    ctx.textAlign = 'right';
    for (let v = lo; v <= hi + step / 2; v += step) {
      ctx.beginPath(); ctx.moveTo(left, Y(v)); ctx.lineTo(left + pw, Y(v)); ctx.stroke();
      ctx.fillText(Number(v.toFixed(6)).toString(), left - 4, Y(v) + 4);
    }
    ctx.textAlign = 'center';
    for (let s = 0; s <= this.windowS; s += this.windowS / 6) {
      const x = X(t0 + s);
      ctx.beginPath(); ctx.moveTo(x, top); ctx.lineTo(x, top + ph); ctx.stroke();
      ctx.fillText(`${Math.round(s - this.windowS)} s`, x, h - 5);
    }
    ctx.strokeStyle = '#9ca3af';
    ctx.strokeRect(left, top, pw, ph);
    ctx.save();
    ctx.beginPath(); ctx.rect(left, top, pw, ph); ctx.clip();
    ctx.lineWidth = 1.5;
    for (const s of series) {
      ctx.strokeStyle = s.color;
      ctx.beginPath();
      let drawing = false;
      for (const [t, values] of rows) {
        if (t < t0 - 1) continue;
        const v = s.get(values);
        if (v === null || v === undefined) { drawing = false; continue; }
        if (drawing) ctx.lineTo(X(t), Y(v)); else ctx.moveTo(X(t), Y(v));
        drawing = true;
      }
      ctx.stroke();
    }
    ctx.restore();
    if (note) {
      ctx.textAlign = 'center';
      ctx.fillStyle = '#b45309';
      ctx.fillText(note, left + pw / 2, top + 14);
    }
    ctx.textAlign = 'start';
  }
}
