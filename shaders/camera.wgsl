// Pinhole cameras, mirroring src/cpu/camera.rs. Pixels are vec2 (u, v); the laws add the
// homogeneous 1 (points) or 0 (velocities).

struct Pixel {
    uv: vec2<f32>,
    in_front: bool,
}

// cP = Rᵀ (P - C)
fn to_camera(cam: Camera, p: vec3<f32>) -> vec3<f32> {
    return transpose(cam.r) * (p - cam.c.xyz);
}

// K cP / cP_z, when the point is in front of the camera.
fn project(cam: Camera, p: vec3<f32>) -> Pixel {
    let cp = to_camera(cam, p);
    if (cp.z > 0.0) {
        return Pixel(cam.k.xy * (cp.xy / cp.z) + cam.k.zw, true);
    }
    return Pixel(vec2<f32>(0.0), false);
}

fn in_image(cam: Camera, uv: vec2<f32>) -> bool {
    return uv.x >= 0.0 && uv.x < cam.size.x && uv.y >= 0.0 && uv.y < cam.size.y;
}

// (1/Z) K [[1,0,-x],[0,1,-y],[0,0,0]] Rᵀ Ṗ
fn pixel_velocity(cam: Camera, p: vec3<f32>, p_dot: vec3<f32>) -> vec2<f32> {
    let cp = to_camera(cam, p);
    let cv = transpose(cam.r) * p_dot;
    let x = cp.x / cp.z;
    let y = cp.y / cp.z;
    return cam.k.xy * vec2<f32>(cv.x - x * cv.z, cv.y - y * cv.z) / cp.z;
}

fn diagonal(cam: Camera) -> f32 {
    return length(cam.size.xy);
}

// OpenCV's plumb_bob lens distortion, mirroring cpu::camera::Distortion: d = (k1, k2, p1, p2)
// and k3, on normalised coordinates.
fn distort(d: vec4<f32>, k3: f32, x: vec2<f32>) -> vec2<f32> {
    let r2 = dot(x, x);
    let rho = 1.0 + r2 * (d.x + r2 * (d.y + r2 * k3));
    return vec2<f32>(
        x.x * rho + 2.0 * d.z * x.x * x.y + d.w * (r2 + 2.0 * x.x * x.x),
        x.y * rho + d.z * (r2 + 2.0 * x.y * x.y) + 2.0 * d.w * x.x * x.y,
    );
}

// The Jacobian of `distort` at x (columns: d/dx, d/dy).
fn distortion_jacobian(d: vec4<f32>, k3: f32, x: vec2<f32>) -> mat2x2<f32> {
    let r2 = dot(x, x);
    let rho = 1.0 + r2 * (d.x + r2 * (d.y + r2 * k3));
    let rho_1 = d.x + r2 * (2.0 * d.y + 3.0 * k3 * r2);
    let cross = 2.0 * x.x * x.y * rho_1 + 2.0 * d.z * x.x + 2.0 * d.w * x.y;
    return mat2x2<f32>(
        vec2<f32>(rho + 2.0 * x.x * x.x * rho_1 + 2.0 * d.z * x.y + 6.0 * d.w * x.x, cross),
        vec2<f32>(cross, rho + 2.0 * x.y * x.y * rho_1 + 6.0 * d.z * x.y + 2.0 * d.w * x.x),
    );
}

struct Undistorted {
    x: vec2<f32>,
    ok: bool,
}

// Newton's iterations and tolerance (normalised) of an undistortion in f32: the CPU's 20 and
// 1e-14 cannot be reached in f32, whose residual at |x| near 0.5 rounds to about 6e-8; 4e-7 is
// about 3e-4 px at f = 800.
const UNDISTORT_ITERATIONS: u32 = 20u;
const UNDISTORT_TOLERANCE_F32: f32 = 4e-7;

// The normalised point whose distortion is xd, by Newton's method from xd; not ok when it does
// not converge or its root lies beyond the fold (det J <= 0), as cpu::camera::Distortion says.
fn undistort(d: vec4<f32>, k3: f32, xd: vec2<f32>) -> Undistorted {
    var x = xd;
    for (var i = 0u; i <= UNDISTORT_ITERATIONS; i = i + 1u) {
        let residual = distort(d, k3, x) - xd;
        let j = distortion_jacobian(d, k3, x);
        let det = determinant(j);
        if (length(residual) <= UNDISTORT_TOLERANCE_F32) {
            return Undistorted(x, det > 0.0);
        }
        if (det == 0.0 || !(abs(residual.x) < 1e30 && abs(residual.y) < 1e30)) {
            break;
        }
        let inv = mat2x2<f32>(vec2<f32>(j[1].y, -j[0].y), vec2<f32>(-j[1].x, j[0].x)) * (1.0 / det);
        x = x - inv * residual;
    }
    return Undistorted(x, false);
}

// The raw pixel of the ideal pixel `ideal` (K distort(K⁻¹ ideal)), not in front (not seen)
// beyond the fold; `ideal` itself for an undistorted camera (cpu::camera::Camera::raw).
fn raw_pixel(cam: Camera, ideal: vec2<f32>) -> Pixel {
    if (cam.d2.z == 0.0) {
        return Pixel(ideal, true);
    }
    let x = (ideal - cam.k.zw) / cam.k.xy;
    if (cam.d2.y > 0.0 && !(dot(x, x) < cam.d2.y)) {
        return Pixel(vec2<f32>(0.0), false);
    }
    return Pixel(cam.k.xy * distort(cam.d, cam.d2.x, x) + cam.k.zw, true);
}

// K undistort_D(K⁻¹ m) for intrinsics k = (fx, fy, cx, cy) and coefficients (d, k3)
// (cpu::camera::undistort_pixel); the caller skips it for an undistorted camera.
fn undistort_pixel(k: vec4<f32>, d: vec4<f32>, k3: f32, m: vec2<f32>) -> Undistorted {
    let u = undistort(d, k3, (m - k.zw) / k.xy);
    return Undistorted(k.xy * u.x + k.zw, u.ok);
}

// What a law reads of the raw pixel m: undistorted with its belief (cpu::laws::LawCamera::undistort).
fn law_undistort(cam: LawCamera, m: vec2<f32>) -> Undistorted {
    if (cam.d2.y == 0.0) {
        return Undistorted(m, true);
    }
    return undistort_pixel(cam.k, cam.d, cam.d2.x, m);
}
