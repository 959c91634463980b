// cpu::rng::mulhilo on devices with 64-bit integers (wgpu's SHADER_INT64).

// (high, low) words of the 64-bit product a * b. The low word is the u32 product: taking it
// from the u64 makes LLVM (lavapipe) widen the whole product to 512-bit registers, which
// costs more than the multiply.
fn mulhilo(a: u32, b: u32) -> vec2<u32> {
    return vec2<u32>(u32((u64(a) * u64(b)) >> 32u), a * b);
}
