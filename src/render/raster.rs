//! A small software rasterizer: orthographic cameras, a colour buffer with a z-buffer,
//! filled triangles with a per-pixel shading callback, depth-tested thick lines and discs,
//! and box-filter downsampling (pictures are drawn at a multiple of their size, which
//! anti-aliases edges and lines).

/// A colour with components in `[0, 1]`.
pub type Rgb = [f32; 3];

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn normalize(a: [f64; 3]) -> [f64; 3] {
    let l = dot(a, a).sqrt();
    if l > 0.0 {
        [a[0] / l, a[1] / l, a[2] / l]
    } else {
        a
    }
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// An orthographic camera fitted to a point set.
#[derive(Clone, Copy, Debug)]
pub struct Camera {
    /// Screen x direction (world).
    pub right: [f64; 3],
    /// Screen y direction (world, pointing up).
    pub up: [f64; 3],
    /// Direction towards the viewer (world).
    pub toward: [f64; 3],
    centre: [f64; 2],
    scale: f64,
    size: usize,
    /// Depth extent of the scene (world units), for depth-test tolerances.
    pub depth_extent: f64,
}

impl Camera {
    /// A camera looking along `-toward` with `up` roughly up, scaled so `points` fill an
    /// image of `size × size` pixels but for a margin of `margin` (a fraction) on each side.
    pub fn fit(
        toward: [f64; 3],
        up: [f64; 3],
        points: &[[f64; 3]],
        size: usize,
        margin: f64,
    ) -> Self {
        let toward = normalize(toward);
        let right = normalize(cross(up, toward));
        let up = cross(toward, right);
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for p in points {
            let q = [dot(*p, right), dot(*p, up), dot(*p, toward)];
            for k in 0..3 {
                lo[k] = lo[k].min(q[k]);
                hi[k] = hi[k].max(q[k]);
            }
        }
        if !lo[0].is_finite() {
            lo = [0.0; 3];
            hi = [1.0; 3];
        }
        let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-12);
        Self {
            right,
            up,
            toward,
            centre: [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0],
            scale: size as f64 * (1.0 - 2.0 * margin) / extent,
            size,
            depth_extent: (hi[2] - lo[2]).max(extent),
        }
    }

    /// Screen position (pixels, y down) and depth (larger is nearer) of a world point.
    pub fn project(&self, p: [f64; 3]) -> [f32; 3] {
        let h = self.size as f64 / 2.0;
        [
            (h + (dot(p, self.right) - self.centre[0]) * self.scale) as f32,
            (h - (dot(p, self.up) - self.centre[1]) * self.scale) as f32,
            dot(p, self.toward) as f32,
        ]
    }

    /// A direction given in camera coordinates (right, up, toward) in world coordinates.
    pub fn world_direction(&self, d: [f64; 3]) -> [f64; 3] {
        normalize([
            d[0] * self.right[0] + d[1] * self.up[0] + d[2] * self.toward[0],
            d[0] * self.right[1] + d[1] * self.up[1] + d[2] * self.toward[1],
            d[0] * self.right[2] + d[1] * self.up[2] + d[2] * self.toward[2],
        ])
    }
}

/// A colour buffer with a z-buffer.
#[derive(Clone, Debug)]
pub struct Canvas {
    /// Width and height in pixels.
    pub size: usize,
    /// Colours, row by row.
    pub colour: Vec<Rgb>,
    /// Depth of the nearest surface drawn so far (`-inf` where none).
    pub depth: Vec<f32>,
}

fn edge(a: [f32; 3], b: [f32; 3], p: [f32; 2]) -> f32 {
    (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
}

impl Canvas {
    /// A canvas filled with `background`.
    pub fn new(size: usize, background: Rgb) -> Self {
        Self {
            size,
            colour: vec![background; size * size],
            depth: vec![f32::NEG_INFINITY; size * size],
        }
    }

    /// Fills a triangle given in screen coordinates (from [`Camera::project`]), keeping
    /// the nearest surface; `shade(x, y, barycentric)` gives the colour of a visible pixel.
    pub fn triangle<F: FnMut(usize, usize, [f32; 3]) -> Rgb>(
        &mut self,
        a: [f32; 3],
        b: [f32; 3],
        c: [f32; 3],
        mut shade: F,
    ) {
        let area = edge(a, b, [c[0], c[1]]);
        if !(area.abs() > 1e-12) {
            return;
        }
        let n = self.size as f32;
        let x0 = a[0].min(b[0]).min(c[0]).floor().max(0.0);
        let x1 = a[0].max(b[0]).max(c[0]).ceil().min(n - 1.0);
        let y0 = a[1].min(b[1]).min(c[1]).floor().max(0.0);
        let y1 = a[1].max(b[1]).max(c[1]).ceil().min(n - 1.0);
        if !(x0 <= x1 && y0 <= y1) {
            return;
        }
        let eps = -1e-4;
        for y in y0 as usize..=y1 as usize {
            for x in x0 as usize..=x1 as usize {
                let p = [x as f32 + 0.5, y as f32 + 0.5];
                let w0 = edge(b, c, p) / area;
                let w1 = edge(c, a, p) / area;
                let w2 = 1.0 - w0 - w1;
                if w0 < eps || w1 < eps || w2 < eps {
                    continue;
                }
                let z = w0 * a[2] + w1 * b[2] + w2 * c[2];
                let i = y * self.size + x;
                if z > self.depth[i] {
                    self.depth[i] = z;
                    self.colour[i] = shade(x, y, [w0, w1, w2]);
                }
            }
        }
    }

    /// Draws a segment of `width` pixels in screen coordinates, blended with opacity
    /// `alpha`, where it is no more than `bias` behind the nearest surface.
    pub fn line(
        &mut self,
        a: [f32; 3],
        b: [f32; 3],
        width: f32,
        colour: Rgb,
        alpha: f32,
        bias: f32,
    ) {
        let r = width / 2.0;
        let n = self.size as f32;
        let x0 = (a[0].min(b[0]) - r).floor().max(0.0);
        let x1 = (a[0].max(b[0]) + r).ceil().min(n - 1.0);
        let y0 = (a[1].min(b[1]) - r).floor().max(0.0);
        let y1 = (a[1].max(b[1]) + r).ceil().min(n - 1.0);
        if !(x0 <= x1 && y0 <= y1) {
            return;
        }
        let d = [b[0] - a[0], b[1] - a[1]];
        let dd = d[0] * d[0] + d[1] * d[1];
        for y in y0 as usize..=y1 as usize {
            for x in x0 as usize..=x1 as usize {
                let p = [x as f32 + 0.5 - a[0], y as f32 + 0.5 - a[1]];
                let t = if dd > 0.0 {
                    ((p[0] * d[0] + p[1] * d[1]) / dd).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let q = [p[0] - t * d[0], p[1] - t * d[1]];
                if q[0] * q[0] + q[1] * q[1] > r * r {
                    continue;
                }
                let z = a[2] + t * (b[2] - a[2]);
                let i = y * self.size + x;
                if z + bias >= self.depth[i] {
                    let c = &mut self.colour[i];
                    for k in 0..3 {
                        c[k] += alpha * (colour[k] - c[k]);
                    }
                }
            }
        }
    }

    /// Draws a disc of radius `r` with a ring of width `ring` in `outline`, when its centre
    /// is no more than `bias` behind the nearest surface.
    pub fn disc(&mut self, c: [f32; 3], r: f32, ring: f32, fill: Rgb, outline: Rgb, bias: f32) {
        let n = self.size as f32;
        if !(c[0] >= 0.0 && c[1] >= 0.0 && c[0] < n && c[1] < n) {
            return;
        }
        // Visible when the surface somewhere under the disc is not in front of it (so points
        // on a silhouette still show).
        let (cx, cy) = (c[0] as isize, c[1] as isize);
        let reach = r.ceil() as isize;
        let mut visible = false;
        'probe: for dy in -reach..=reach {
            for dx in -reach..=reach {
                let (x, y) = (cx + dx, cy + dy);
                if x < 0 || y < 0 || x >= self.size as isize || y >= self.size as isize {
                    continue;
                }
                if (dx * dx + dy * dy) as f32 <= r * r
                    && c[2] + bias >= self.depth[y as usize * self.size + x as usize]
                {
                    visible = true;
                    break 'probe;
                }
            }
        }
        if !visible {
            return;
        }
        let outer = r + ring;
        let x0 = (c[0] - outer).floor().max(0.0) as usize;
        let x1 = (c[0] + outer).ceil().min(n - 1.0) as usize;
        let y0 = (c[1] - outer).floor().max(0.0) as usize;
        let y1 = (c[1] + outer).ceil().min(n - 1.0) as usize;
        for y in y0..=y1 {
            for x in x0..=x1 {
                let dx = x as f32 + 0.5 - c[0];
                let dy = y as f32 + 0.5 - c[1];
                let d = (dx * dx + dy * dy).sqrt();
                if d <= r {
                    self.colour[y * self.size + x] = fill;
                } else if d <= outer {
                    self.colour[y * self.size + x] = outline;
                }
            }
        }
    }

    /// The canvas reduced by `factor` (box filter) as 8-bit RGB rows.
    pub fn downsample(&self, factor: usize) -> (usize, Vec<u8>) {
        let factor = factor.max(1);
        let out = self.size / factor;
        let mut bytes = Vec::with_capacity(out * out * 3);
        let w = 1.0 / (factor * factor) as f32;
        for y in 0..out {
            for x in 0..out {
                let mut s = [0.0f32; 3];
                for dy in 0..factor {
                    let row = (y * factor + dy) * self.size;
                    for dx in 0..factor {
                        let c = self.colour[row + x * factor + dx];
                        for k in 0..3 {
                            s[k] += c[k];
                        }
                    }
                }
                for v in s {
                    bytes.push((v * w * 255.0).round().clamp(0.0, 255.0) as u8);
                }
            }
        }
        (out, bytes)
    }
}
