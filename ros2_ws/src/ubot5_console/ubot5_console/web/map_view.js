// A map canvas: the planner's occupancy grid (colours of thesis Figure 5.3) or its potential
// as a heat map, with the start, goals, streamline and robot drawn on top. World coordinates
// are in the grid frame [m]; the canvas shows the grid's own axes (x right, y up).

const CELL_COLORS = {
  0: [255, 255, 255],     // free
  100: [0, 0, 0],         // border / known obstacle
  70: [139, 69, 19],      // obstacle sensed by a bump (brown)
  255: [205, 205, 205],   // unknown (-1)
};
const NO_VALUE_COLOR = [60, 60, 60];
// Viridis, 9 stops, interpolated to 256 entries.
const VIRIDIS = [[68, 1, 84], [71, 44, 122], [59, 81, 139], [44, 113, 142], [33, 144, 141],
  [39, 173, 129], [92, 200, 99], [170, 220, 50], [253, 231, 37]];
export const HEAT_LUT = (() => {
  const lut = [];
  for (let i = 0; i < 256; i++) {
    const s = (i / 255) * (VIRIDIS.length - 1);
    const k = Math.min(Math.floor(s), VIRIDIS.length - 2);
    const f = s - k;
    lut.push(VIRIDIS[k].map((c, j) => Math.round(c + f * (VIRIDIS[k + 1][j] - c))));
  }
  return lut;
})();
const ROBOT_RADIUS_M = 0.22;
const MARGIN_PX = 6;

export function decodeBase64(text) {
  const raw = atob(text);
  const out = new Uint8Array(raw.length);
  for (let i = 0; i < raw.length; i++) out[i] = raw.charCodeAt(i);
  return out;
}

function gridCellColor(v) {
  if (v in CELL_COLORS) return CELL_COLORS[v];
  if (v <= 100) {            // other occupancy probabilities: grey by value
    const g = Math.round(255 - 2.55 * v);
    return [g, g, g];
  }
  return CELL_COLORS[255];
}

export class MapView {
  constructor(canvas, kind, onClick) {
    this.canvas = canvas;
    this.kind = kind;          // "grid" or "potential"
    this.geometry = null;
    this.image = null;         // offscreen canvas, one pixel per cell
    this.layerNote = '';
    canvas.addEventListener('click', (event) => {
      const rect = canvas.getBoundingClientRect();
      const world = this.toWorld(event.clientX - rect.left, event.clientY - rect.top);
      onClick(world, event);
    });
  }

  setGrid(grid) {
    if (!grid || grid.invalid) {
      this.geometry = null;
      if (this.kind === 'grid') this.image = null;
      return;
    }
    this.geometry = grid;
    if (this.kind === 'grid') this.image = this._cellsImage(grid, decodeBase64(grid.cells),
      gridCellColor);
  }

  setPotential(potential) {
    if (!potential || potential.invalid) {
      this.image = null;
      return;
    }
    this.image = this._cellsImage(potential, decodeBase64(potential.cells),
      (v) => (v === 0 ? NO_VALUE_COLOR : HEAT_LUT[v]));
  }

  _cellsImage(layer, cells, colorOf) {
    const { width, height } = layer;
    const image = document.createElement('canvas');
    image.width = width;
    image.height = height;
    const ctx = image.getContext('2d');
    const data = ctx.createImageData(width, height);
    for (let row = 0; row < height; row++) {
      const y = height - 1 - row;  // row 0 of the grid is at the bottom
      for (let col = 0; col < width; col++) {
        const [r, g, b] = colorOf(cells[row * width + col]);
        const k = 4 * (y * width + col);
        data.data[k] = r; data.data[k + 1] = g; data.data[k + 2] = b; data.data[k + 3] = 255;
      }
    }
    ctx.putImageData(data, 0, 0);
    return image;
  }

  // Canvas CSS pixels <-> grid-frame metres.
  _layout() {
    const g = this.geometry;
    const w = this.canvas.clientWidth || this.canvas.width;
    const h = this.canvas.clientHeight || this.canvas.height;
    const sizeX = g.width * g.resolution_m;
    const sizeY = g.height * g.resolution_m;
    const scale = Math.min((w - 2 * MARGIN_PX) / sizeX, (h - 2 * MARGIN_PX) / sizeY);
    return { scale, sizeX, sizeY, offX: (w - sizeX * scale) / 2, offY: (h - sizeY * scale) / 2 };
  }

  toCanvas(x, y) {
    const g = this.geometry;
    const L = this._layout();
    const [ox, oy, yaw] = g.origin;
    const dx = x - ox; const dy = y - oy;
    const lx = Math.cos(yaw) * dx + Math.sin(yaw) * dy;
    const ly = -Math.sin(yaw) * dx + Math.cos(yaw) * dy;
    return [L.offX + lx * L.scale, L.offY + (L.sizeY - ly) * L.scale];
  }

  toWorld(px, py) {
    if (!this.geometry) return null;
    const g = this.geometry;
    const L = this._layout();
    const lx = (px - L.offX) / L.scale;
    const ly = L.sizeY - (py - L.offY) / L.scale;
    if (lx < 0 || ly < 0 || lx > L.sizeX || ly > L.sizeY) return null;
    const [ox, oy, yaw] = g.origin;
    return [ox + Math.cos(yaw) * lx - Math.sin(yaw) * ly,
      oy + Math.sin(yaw) * lx + Math.cos(yaw) * ly];
  }

  // scene: {gridState, layerState, pose, poseState, start, goals, path, note}
  draw(scene) {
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
    if (!this.geometry) {
      this._note(ctx, w, h, scene.note || 'no grid');
      return;
    }
    const L = this._layout();
    const g = this.geometry;
    if (this.image) {
      ctx.imageSmoothingEnabled = false;
      ctx.drawImage(this.image, L.offX, L.offY, L.sizeX * L.scale, L.sizeY * L.scale);
    }
    ctx.strokeStyle = '#9ca3af';
    ctx.lineWidth = 1;
    ctx.strokeRect(L.offX, L.offY, L.sizeX * L.scale, L.sizeY * L.scale);
    const cellPx = Math.max(7, g.resolution_m * L.scale);

    if (scene.path && scene.path.length > 1) {
      ctx.strokeStyle = scene.pathOk ? '#2563eb' : '#93a3b8';
      ctx.setLineDash(scene.pathOk ? [] : [5, 4]);
      ctx.lineWidth = 2.5;
      ctx.beginPath();
      scene.path.forEach(([x, y], i) => {
        const [px, py] = this.toCanvas(x, y);
        if (i === 0) ctx.moveTo(px, py); else ctx.lineTo(px, py);
      });
      ctx.stroke();
      ctx.setLineDash([]);
    }
    const square = (x, y, fill, ok) => {
      const [px, py] = this.toCanvas(x, y);
      ctx.fillStyle = ok ? fill : '#9ca3af';
      ctx.fillRect(px - cellPx / 2, py - cellPx / 2, cellPx, cellPx);
      ctx.strokeStyle = '#111827';
      ctx.lineWidth = 1;
      ctx.strokeRect(px - cellPx / 2, py - cellPx / 2, cellPx, cellPx);
    };
    if (scene.start) square(scene.start.x, scene.start.y, '#16a34a', scene.startOk);
    for (const [x, y] of scene.goals || []) square(x, y, '#dc2626', scene.goalsOk);

    if (scene.pose) this._robot(ctx, scene.pose, scene.poseOk, L.scale);
    if (scene.note) this._note(ctx, w, h, scene.note, true);
  }

  _robot(ctx, pose, ok, scale) {
    const [px, py] = this.toCanvas(pose.x, pose.y);
    const r = Math.max(6, ROBOT_RADIUS_M * scale);
    // Heading in canvas coordinates: the grid's yaw turns the world, y is flipped.
    const heading = pose.yaw - this.geometry.origin[2];
    ctx.beginPath();
    ctx.arc(px, py, r, 0, 2 * Math.PI);
    ctx.fillStyle = ok ? 'rgba(245, 158, 11, 0.85)' : 'rgba(156, 163, 175, 0.35)';
    ctx.fill();
    ctx.setLineDash(ok ? [] : [3, 3]);
    ctx.strokeStyle = ok ? '#78350f' : '#6b7280';
    ctx.lineWidth = 1.5;
    ctx.stroke();
    ctx.beginPath();
    ctx.moveTo(px, py);
    ctx.lineTo(px + 1.7 * r * Math.cos(heading), py - 1.7 * r * Math.sin(heading));
    ctx.lineWidth = 2.5;
    ctx.stroke();
    ctx.setLineDash([]);
  }

  _note(ctx, w, h, text, banner = false) {
    ctx.font = '13px "DejaVu Sans", sans-serif';
    ctx.textAlign = 'center';
    if (banner) {
      const tw = ctx.measureText(text).width + 16;
      ctx.fillStyle = 'rgba(255, 247, 237, 0.92)';
      ctx.fillRect((w - tw) / 2, 8, tw, 22);
      ctx.fillStyle = '#b45309';
      ctx.fillText(text, w / 2, 23);
    } else {
      ctx.fillStyle = '#6b7280';
      ctx.fillText(text, w / 2, h / 2);
    }
    ctx.textAlign = 'start';
  }
}
