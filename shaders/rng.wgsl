// Counter-based random numbers, mirroring src/cpu/rng.rs: Philox4x32-10 keyed by
// (seed, trial, stream, step), bit for bit; only the conversion to float is f32 here.
// `mulhilo` comes from rng_int64.wgsl or rng_int32.wgsl (see src/gpu/shader.rs).

const PHILOX_M0: u32 = 0xD2511F53u;
const PHILOX_M1: u32 = 0xCD9E8D57u;
const PHILOX_W0: u32 = 0x9E3779B9u;
const PHILOX_W1: u32 = 0xBB67AE85u;

const STREAM_PIXEL_NOISE: u32 = 1u;
const STREAM_ENCODER_NOISE: u32 = 2u;

fn philox4x32_10(counter: vec4<u32>, key: vec2<u32>) -> vec4<u32> {
    var c = counter;
    var k = key;
    for (var round = 0u; round < 10u; round = round + 1u) {
        if (round > 0u) {
            k = k + vec2<u32>(PHILOX_W0, PHILOX_W1);
        }
        let p0 = mulhilo(PHILOX_M0, c.x);
        let p1 = mulhilo(PHILOX_M1, c.z);
        c = vec4<u32>(p1.x ^ c.y ^ k.x, p1.y, p0.x ^ c.w ^ k.y, p0.y);
    }
    return c;
}

// key = (seed low, seed high, trial, 0); counter layout [step, stream, trial, 0].
fn draw(key: vec4<u32>, stream: u32, step: u32) -> vec4<u32> {
    return philox4x32_10(vec4<u32>(step, stream, key.z, 0u), key.xy);
}

fn uniform_open(word: u32) -> f32 {
    return (f32(word >> 8u) + 0.5) * (1.0 / 16777216.0);
}

// Two standard normal numbers (Box-Muller).
fn normal_pair(a: u32, b: u32) -> vec2<f32> {
    let r = sqrt(-2.0 * log(uniform_open(a)));
    let phi = 6.283185307179586 * uniform_open(b);
    let sc = sin_cos(phi);
    return vec2<f32>(r * sc.y, r * sc.x);
}
