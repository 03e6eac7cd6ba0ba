// Each arm's endpoint force as an arrow with its magnitude, in the base frame (REP 103):
// a top view (x forward = up, y left = left) and a side view (x forward = right, z up).

const ARM_Y_M = 0.17;   // shoulders at y = +-0.17 m
const HAND_X_M = 0.3;
const COLORS = { left: '#7c3aed', right: '#0891b2' };

function arrow(ctx, x0, y0, dx, dy, color, dashed) {
  const len = Math.hypot(dx, dy);
  ctx.strokeStyle = color; ctx.fillStyle = color;
  ctx.lineWidth = 2.5;
  ctx.setLineDash(dashed ? [4, 3] : []);
  ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x0 + dx, y0 + dy); ctx.stroke();
  ctx.setLineDash([]);
  if (len < 3) return;
  const ux = dx / len; const uy = dy / len; const head = Math.min(9, len * 0.5);
  ctx.beginPath();
  ctx.moveTo(x0 + dx, y0 + dy);
  ctx.lineTo(x0 + dx - head * ux - head * 0.5 * uy, y0 + dy - head * uy + head * 0.5 * ux);
  ctx.lineTo(x0 + dx - head * ux + head * 0.5 * uy, y0 + dy - head * uy - head * 0.5 * ux);
  ctx.closePath(); ctx.fill();
}

export class ForceView {
  constructor(canvas) { this.canvas = canvas; }

  // arms: {left: {force_n: [x,y,z], magnitude_n, state}, right: ...}; state ok|stale|...
  draw(arms) {
    const canvas = this.canvas;
    const dpr = window.devicePixelRatio || 1;
    const w = canvas.clientWidth || canvas.width;
    const h = canvas.clientHeight || canvas.height;
    if (canvas.width !== Math.round(w * dpr)) {
      canvas.width = Math.round(w * dpr); canvas.height = Math.round(h * dpr);
    }
    const ctx = canvas.getContext('2d');
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, w, h);
    let fmax = 5;
    for (const a of Object.values(arms)) if (a && a.force_n) fmax = Math.max(fmax, a.magnitude_n);
    const half = w / 2;
    const pxPerN = (Math.min(half, h) * 0.36) / fmax;
    const pxPerM = Math.min(half, h) * 0.9;
    ctx.font = '11px "DejaVu Sans", sans-serif';
    ctx.fillStyle = '#6b7280';
    ctx.fillText('top view (x forward ↑, y left ←)', 6, 13);
    ctx.fillText('side view (x forward →, z up ↑)', half + 6, 13);
    ctx.fillText(`arrow scale: ${fmax.toFixed(0)} N = ${(fmax * pxPerN).toFixed(0)} px`, 6, h - 5);
    // Top view: robot body and shoulders.
    const cx = half * 0.6; const cy = h * 0.62;
    ctx.strokeStyle = '#9ca3af'; ctx.lineWidth = 1;
    ctx.strokeRect(cx - 0.2 * pxPerM, cy - 0.08 * pxPerM, 0.4 * pxPerM, 0.16 * pxPerM);
    // Side view: body column and wheel.
    const sx = half + half * 0.35; const sy = h * 0.72;
    ctx.beginPath(); ctx.arc(sx, sy + 0.1 * pxPerM, 0.1 * pxPerM, 0, 2 * Math.PI); ctx.stroke();
    ctx.strokeRect(sx - 0.06 * pxPerM, sy - 0.45 * pxPerM, 0.12 * pxPerM, 0.45 * pxPerM);
    for (const [name, side] of [['left', 1], ['right', -1]]) {
      const a = arms[name];
      const color = a && a.state === 'ok' ? COLORS[name] : '#9ca3af';
      const hx = cx - side * ARM_Y_M * pxPerM; const hy = cy - HAND_X_M * pxPerM;
      ctx.beginPath(); ctx.arc(hx, hy, 5, 0, 2 * Math.PI); ctx.fillStyle = color; ctx.fill();
      const label = (text) => {  // one line per arm in the top view's upper left corner
        ctx.fillStyle = color;
        ctx.fillText(text, 6, side > 0 ? 30 : 44);
      };
      if (!a || !a.force_n) { label(`${name}: ${a ? a.state : 'no data'}`); continue; }
      const [fx, fy, fz] = a.force_n;
      const dashed = a.state !== 'ok';
      arrow(ctx, hx, hy, -fy * pxPerN, -fx * pxPerN, color, dashed);
      label(`${name} ${a.magnitude_n.toFixed(2)} N${dashed ? ` (${a.state})` : ''}`);
      const shx = sx + HAND_X_M * pxPerM; const shy = sy - (0.45 + side * 0.02) * pxPerM;
      ctx.beginPath(); ctx.arc(shx, shy, 4, 0, 2 * Math.PI); ctx.fillStyle = color; ctx.fill();
      arrow(ctx, shx, shy, fx * pxPerN, -fz * pxPerN, color, dashed);
    }
  }
}
