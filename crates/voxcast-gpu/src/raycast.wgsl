// voxcast's GPU ray caster: one invocation per pixel, uniform steps on the CPU's lattice.
//
// The host sets every ray up exactly as the CPU does (`RaySpace::clip_offset`, in f64, then
// f32: the first sample, the step and the count, voxel space), so the samples are the CPU's
// `start + step·i`. Everything after that is the CPU's arithmetic in its order: trilinear on
// the native voxel values, the baked, step-corrected TF table, central differences,
// Blinn–Phong, gradient opacity, the compositors and reducers of `composite.rs`, the iso
// crossings of `iso.rs`. The host replaces the `@NAME@` constants before compiling, so each
// configuration is its own pipeline and the branches below fold away.

const VOXEL: u32 = @VOXEL@u;      // 0 u8, 1 u16, 2 i16, 3 f32
const FILTER: u32 = @FILTER@u;    // 0 nearest, 1 trilinear
const MODE: u32 = @MODE@u;        // 0 dvr, 1 mip, 2 minip, 3 average, 4 lmip, 5 iso
const SHADED: bool = @SHADED@;
const GRADIENT_OPACITY: bool = @GRADIENT_OPACITY@;
const BACK_TO_FRONT: bool = @BACK_TO_FRONT@;
// DVR: leap over the macrocells this frame's TF makes invisible (`skip.rs`).
const SKIP: bool = @SKIP@;
// The macrocell side in cells (`volume::MACROCELL`).
const MACROCELL: u32 = 8u;

struct Params {
    // nx, ny, nz, image width
    dims: vec4<u32>,
    // index offsets to the next voxel along x, y, z (0 along an axis of one voxel); image height
    strides: vec4<u32>,
    // 1, nx, nx·ny; the number of isosurfaces
    rows: vec4<u32>,
    // the highest lower-corner index of a trilinear cell per axis, max(n − 2, 0)
    cell_hi: vec4<i32>,
    // n − 1 per axis; the smallest gradient with a direction
    hi: vec4<f32>,
    // the spacing per axis; the early-ray-termination threshold (above 1: never)
    spacing: vec4<f32>,
    // D^{-T} by columns
    gradient0: vec4<f32>,
    gradient1: vec4<f32>,
    gradient2: vec4<f32>,
    // the table's lo, scale, top (last index as f32); the LMIP threshold
    lut: vec4<f32>,
    // associated RGBA
    background: vec4<f32>,
    // ambient, diffuse, specular, shininess
    shading: vec4<f32>,
    // the table's last index, gradient-opacity points, their offset in `extras`, 0
    counts: vec4<u32>,
    // the macrocell grid's dims (blocks per axis, x fastest in `visible`), 0
    blocks: vec4<u32>,
};

struct RayIn {
    // first sample (voxel space); w: the sample count (bits)
    start: vec4<f32>,
    // offset between samples (voxel space)
    step: vec4<f32>,
    // unit direction towards the light (world); w: 1 where the ray meets the volume
    light: vec4<f32>,
};

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read> voxels: array<u32>;
@group(0) @binding(2) var<storage, read> rays: array<RayIn>;
@group(0) @binding(3) var<storage, read> lut: array<vec4<f32>>;
// Isosurfaces sorted by value, two entries each ((value, alpha, 0, 0), (rgb, 0)), then the
// gradient-opacity points ((magnitude, factor, 0, 0)).
@group(0) @binding(4) var<storage, read> extras: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> pixels: array<vec4<f32>>;
// Per pixel: the first isosurface hit (voxel space, bits; in DVR, x: the samples leapt over)
// and samples | hit << 30 | stopped << 31.
@group(0) @binding(6) var<storage, read_write> aux: array<vec4<u32>>;
// One bit per macrocell (bit m % 32 of word m / 32): 1 where this frame's TF can see a value
// of the block's range (`TransferLut::any_visible`), as the CPU's skip grid marks it.
@group(0) @binding(7) var<storage, read> visible: array<u32>;

// Voxel `index` as f32 (`Voxel::to_f32`: exact for every type).
fn voxel(index: u32) -> f32 {
    if VOXEL == 0u {
        return f32((voxels[index >> 2u] >> ((index & 3u) * 8u)) & 0xffu);
    }
    if VOXEL == 1u {
        return f32((voxels[index >> 1u] >> ((index & 1u) * 16u)) & 0xffffu);
    }
    if VOXEL == 2u {
        let bits = (voxels[index >> 1u] >> ((index & 1u) * 16u)) & 0xffffu;
        return f32(bitcast<i32>(bits << 16u) >> 16u);
    }
    return bitcast<f32>(voxels[index]);
}

fn lerp(a: f32, b: f32, t: f32) -> f32 {
    return a + (b - a) * t;
}

// `Trilinear::value` / `Nearest::value` (sample/mod.rs).
fn value(p: vec3<f32>) -> f32 {
    if FILTER == 0u {
        let i = min(u32(clamp(p.x, 0.0, P.hi.x) + 0.5), P.dims.x - 1u);
        let j = min(u32(clamp(p.y, 0.0, P.hi.y) + 0.5), P.dims.y - 1u);
        let k = min(u32(clamp(p.z, 0.0, P.hi.z) + 0.5), P.dims.z - 1u);
        return voxel(i + P.rows.y * j + P.rows.z * k);
    }
    let x = min(max(p.x, 0.0), P.hi.x);
    let y = min(max(p.y, 0.0), P.hi.y);
    let z = min(max(p.z, 0.0), P.hi.z);
    let i = min(i32(x), P.cell_hi.x);
    let j = min(i32(y), P.cell_hi.y);
    let k = min(i32(z), P.cell_hi.z);
    let fx = x - f32(i);
    let fy = y - f32(j);
    let fz = z - f32(k);
    let sx = P.strides.x;
    let sy = P.strides.y;
    let sz = P.strides.z;
    let base = u32(i) + P.rows.y * u32(j) + P.rows.z * u32(k);
    let c00 = lerp(voxel(base), voxel(base + sx), fx);
    let c10 = lerp(voxel(base + sy), voxel(base + sy + sx), fx);
    let c01 = lerp(voxel(base + sz), voxel(base + sz + sx), fx);
    let c11 = lerp(voxel(base + sz + sy), voxel(base + sz + sy + sx), fx);
    return lerp(lerp(c00, c10, fy), lerp(c01, c11, fy), fz);
}

// `central_differences`: one-sided at the border, zero along an axis of one voxel; then
// D^{-T} to world space.
fn world_gradient(p: vec3<f32>) -> vec3<f32> {
    var g = vec3<f32>(0.0);
    for (var axis = 0u; axis < 3u; axis++) {
        let hi = P.hi[axis];
        if hi <= 0.0 {
            continue;
        }
        let x = clamp(p[axis], 0.0, hi);
        let a = max(x - 1.0, 0.0);
        let b = min(x + 1.0, hi);
        var pa = p;
        var pb = p;
        pa[axis] = a;
        pb[axis] = b;
        g[axis] = (value(pb) - value(pa)) / ((b - a) * P.spacing[axis]);
    }
    return P.gradient0.xyz * g.x + P.gradient1.xyz * g.y + P.gradient2.xyz * g.z;
}

// `TransferLut::lookup`.
fn lookup(v: f32) -> vec4<f32> {
    let x = min(max((v - P.lut.x) * P.lut.y, 0.0), P.lut.z);
    let i = u32(x);
    let f = x - f32(i);
    let a = lut[i];
    let b = lut[min(i + 1u, P.counts.x)];
    return a + (b - a) * f;
}

// `x^n` as shade.rs takes it: repeated squaring for a whole n up to 64, else pow.
fn power(x: f32, n: f32) -> f32 {
    let whole = i32(n);
    if f32(whole) == n && whole >= 0 && whole <= 64 {
        var base = x;
        var e = whole;
        var acc = 1.0;
        while e > 0 {
            if (e & 1) == 1 {
                acc *= base;
            }
            base *= base;
            e >>= 1u;
        }
        return acc;
    }
    if x <= 0.0 {
        return select(1.0, 0.0, n > 0.0);
    }
    return pow(x, n);
}

// `BlinnPhong::shade`: a two-sided headlight.
fn shade(rgb: vec3<f32>, normal: vec3<f32>, light: vec3<f32>) -> vec3<f32> {
    let s = P.shading;
    let n_dot_l = abs(dot(normal, light));
    var specular = 0.0;
    if s.z > 0.0 {
        specular = power(n_dot_l, s.w);
    }
    return rgb * (s.x + s.y * n_dot_l) + vec3<f32>(s.z * specular);
}

// `GradientOpacity::factor_at`: piecewise linear, clamped outside the points.
fn gradient_factor(m: f32) -> f32 {
    let n = P.counts.y;
    let o = P.counts.z;
    var i = 0u;
    while i < n && extras[o + i].x < m {
        i++;
    }
    if i == 0u {
        return extras[o].y;
    }
    if i == n {
        return extras[o + n - 1u].y;
    }
    let p0 = extras[o + i - 1u];
    let p1 = extras[o + i];
    let t = (m - p0.x) / (p1.x - p0.x);
    return (1.0 - t) * p0.y + t * p1.y;
}

// `show_value`: a value through the TF (its own opacity) over the background.
fn show(v: f32) -> vec4<f32> {
    let c = lookup(v);
    return vec4<f32>(c.xyz * c.w, c.w) + (1.0 - c.w) * P.background;
}

// `iso::refine`: bisection, then the linear root of the last bracket.
fn refine(a: vec3<f32>, b: vec3<f32>, fa: f32, fb: f32, iso: f32) -> f32 {
    var lo = 0.0;
    var hi = 1.0;
    var flo = fa - iso;
    var fhi = fb - iso;
    if flo == 0.0 {
        return 0.0;
    }
    for (var s = 0u; s < 24u; s++) {
        let mid = 0.5 * (lo + hi);
        let fm = value(a + (b - a) * mid) - iso;
        if fm == 0.0 {
            return mid;
        }
        if (fm < 0.0) == (flo < 0.0) {
            lo = mid;
            flo = fm;
        } else {
            hi = mid;
            fhi = fm;
        }
    }
    let denom = flo - fhi;
    if denom != 0.0 {
        return lo + (hi - lo) * (flo / denom);
    }
    return 0.5 * (lo + hi);
}

fn crosses(fa: f32, fb: f32, iso: f32) -> bool {
    return (fa < iso && fb >= iso) || (fa > iso && fb <= iso);
}

// `SkipGrid::block_of`: the block of the trilinear cell that holds `p`, clamped as `value`
// clamps it.
fn block_of(p: vec3<f32>) -> vec3<u32> {
    var c = vec3<u32>(0u);
    for (var a = 0u; a < 3u; a++) {
        let x = min(max(p[a], 0.0), P.hi[a]);
        let i = u32(min(i32(x), P.cell_hi[a]));
        c[a] = min(i / MACROCELL, P.blocks[a] - 1u);
    }
    return c;
}

fn block_visible(c: vec3<u32>) -> bool {
    let m = c.x + P.blocks.x * (c.y + P.blocks.y * c.z);
    return ((visible[m >> 5u] >> (m & 31u)) & 1u) == 1u;
}

// `SkipGrid::samples_inside`: how many further samples `p + j·dir` (j = 1, 2, …) stay a
// thousandth of a voxel inside block `c`'s exit faces (all of them for a zero step).
fn samples_inside(p: vec3<f32>, dir: vec3<f32>, c: vec3<u32>) -> u32 {
    var k = 4.0e9;
    for (var a = 0u; a < 3u; a++) {
        let d = dir[a];
        if abs(d) < 1e-12 {
            continue;
        }
        let lo = f32(c[a] * MACROCELL);
        var dist = p[a] - lo;
        if d > 0.0 {
            dist = lo + f32(MACROCELL) - p[a];
        }
        k = min(k, (dist - 1e-3) / abs(d));
    }
    return u32(max(k, 0.0));
}

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let width = P.dims.w;
    let height = P.strides.w;
    if id.x >= width || id.y >= height {
        return;
    }
    let pixel = id.y * width + id.x;
    let ray = rays[pixel];
    let count = bitcast<u32>(ray.start.w);
    let start = ray.start.xyz;
    let step = ray.step.xyz;
    let light = ray.light.xyz;
    let bg = P.background;
    let threshold = P.spacing.w;

    var taken = 0u;
    var skipped = 0u;
    var stopped = false;
    var hit = false;
    var hit_at = vec3<f32>(0.0);
    var out = bg;

    if MODE == 0u {
        // Emission–absorption (integrate.rs, `Emission`).
        var color = vec3<f32>(0.0);
        var alpha_acc = 0.0;
        var acc = bg;
        var dir = step;
        if BACK_TO_FRONT {
            dir = -step;
        }
        // Samples below this index are known to lie in a visible block.
        var checked = 0u;
        for (var s = 0u; s < count; s++) {
            var index = s;
            if BACK_TO_FRONT {
                index = count - 1u - s;
            }
            let p = start + step * f32(index);
            if SKIP && s >= checked {
                // The decision for the run of samples that certainly stay in this block:
                // an invisible block's samples would all look up zero opacity and add
                // nothing, so the ray goes on at the first sample past it (same lattice).
                let c = block_of(p);
                let run = min(samples_inside(p, dir, c), count - 1u - s) + 1u;
                if !block_visible(c) {
                    skipped += run;
                    s += run - 1u;
                    continue;
                }
                checked = s + run;
            }
            taken += 1u;
            let c = lookup(value(p));
            var alpha = c.w;
            if alpha <= 0.0 {
                continue;
            }
            var rgb = c.xyz;
            if SHADED || GRADIENT_OPACITY {
                let g = world_gradient(p);
                let m = length(g);
                if GRADIENT_OPACITY {
                    alpha *= gradient_factor(m);
                    if alpha <= 0.0 {
                        continue;
                    }
                }
                if SHADED && m > P.hi.w {
                    rgb = shade(rgb, g / m, light);
                }
            }
            if BACK_TO_FRONT {
                acc = vec4<f32>(alpha * rgb, alpha) + (1.0 - alpha) * acc;
            } else {
                let w = (1.0 - alpha_acc) * alpha;
                color += w * rgb;
                alpha_acc += w;
                if alpha_acc >= threshold {
                    stopped = true;
                    break;
                }
            }
        }
        if BACK_TO_FRONT {
            out = acc;
        } else {
            out = vec4<f32>(color, alpha_acc) + (1.0 - alpha_acc) * bg;
        }
    } else if MODE == 5u {
        // First-hit isosurfaces, composited front to back (integrate.rs, `FirstHit`).
        let n = P.rows.w;
        var color = vec3<f32>(0.0);
        var alpha_acc = 0.0;
        var a = vec3<f32>(0.0);
        var fa = 0.0;
        var hits_t: array<f32, 16>;
        var hits_k: array<u32, 16>;
        for (var s = 0u; s < count && !stopped; s++) {
            let p = start + step * f32(s);
            taken += 1u;
            let v = value(p);
            if s > 0u {
                var found = 0u;
                for (var k = 0u; k < n; k++) {
                    let iso = extras[2u * k].x;
                    if crosses(fa, v, iso) {
                        let t = refine(a, p, fa, v, iso);
                        // Insertion by t, stable: the nearest first.
                        var at = found;
                        while at > 0u && hits_t[at - 1u] > t {
                            hits_t[at] = hits_t[at - 1u];
                            hits_k[at] = hits_k[at - 1u];
                            at--;
                        }
                        hits_t[at] = t;
                        hits_k[at] = k;
                        found++;
                    }
                }
                for (var h = 0u; h < found; h++) {
                    let surface = extras[2u * hits_k[h]];
                    let surface_rgb = extras[2u * hits_k[h] + 1u].xyz;
                    let q = a + (p - a) * hits_t[h];
                    if !hit {
                        hit = true;
                        hit_at = q;
                    }
                    let g = world_gradient(q);
                    let m = length(g);
                    var rgb = surface_rgb;
                    if m > P.hi.w {
                        rgb = shade(surface_rgb, g / m, light);
                    }
                    let w = (1.0 - alpha_acc) * surface.y;
                    color += w * rgb;
                    alpha_acc += w;
                    if alpha_acc >= threshold {
                        stopped = true;
                        break;
                    }
                }
            }
            a = p;
            fa = v;
        }
        out = vec4<f32>(color, alpha_acc) + (1.0 - alpha_acc) * bg;
    } else {
        // The projections (composite.rs' reducers), shown through the TF.
        var m = 0.0;
        // Average: a compensated f32 sum (the CPU sums in f64).
        var sum = 0.0;
        var carry = 0.0;
        var previous = 0.0;
        var above = false;
        var found = false;
        var local = 0.0;
        for (var s = 0u; s < count; s++) {
            let v = value(start + step * f32(s));
            if MODE == 4u && above && v < previous {
                found = true;
                local = previous;
                stopped = true;
                break;
            }
            taken += 1u;
            if s == 0u {
                m = v;
            } else if MODE == 1u || MODE == 4u {
                m = max(m, v);
            } else if MODE == 2u {
                m = min(m, v);
            }
            if MODE == 3u {
                let y = v - carry;
                let t = sum + y;
                carry = (t - sum) - y;
                sum = t;
            }
            above = above || v > P.lut.w;
            previous = v;
        }
        if count > 0u {
            var shown = m;
            if MODE == 3u {
                shown = sum / f32(count);
            }
            if MODE == 4u {
                if found {
                    shown = local;
                } else if above {
                    shown = previous;
                }
            }
            out = show(shown);
        }
    }
    pixels[pixel] = out;
    var flags = min(taken, 0x3fffffffu);
    if hit {
        flags |= 1u << 30u;
    }
    if stopped {
        flags |= 1u << 31u;
    }
    var words = bitcast<vec3<u32>>(hit_at);
    if MODE == 0u {
        // DVR has no hit: the samples leapt over instead.
        words.x = skipped;
    }
    aux[pixel] = vec4<u32>(words, flags);
}
