//! Finding a wgpu adapter and opening a device on it.
//!
//! **Hardware vs software.** An adapter is *hardware* when its [`wgpu::DeviceType`] is
//! `DiscreteGpu`, `IntegratedGpu`, `VirtualGpu` (a GPU passed through to a virtual machine) or
//! `Other` (a driver that does not say). It is *software* when the type is `Cpu`: a Vulkan
//! driver that runs the shaders on the CPU, such as Mesa's lavapipe (`llvmpipe`, package
//! `mesa-vulkan-drivers` on Debian/Ubuntu) or SwiftShader. A software adapter computes the same
//! results as a GPU (it is a conformant Vulkan implementation), only more slowly; it is what CI
//! and machines without a GPU use to run the WGSL backend. [`select`] prefers hardware and takes
//! a software adapter only when there is no hardware one.

use super::error::{GpuError, OpenError};
use crate::schema::summary::{DeviceType, GraphicsApi};

/// An open device: everything the runner needs.
pub struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    /// The limits the device was opened with: the adapter's own (not WebGPU's defaults), so
    /// that storage buffers can be as large as the hardware allows.
    pub limits: wgpu::Limits,
}

/// What the caller asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Choice {
    /// A GPU when there is one (hardware first, else software); none is not an error.
    Auto,
    /// A GPU is required: none is an error.
    Gpu,
}

/// The native backends this build can use (Vulkan here; Metal and DX12 where compiled in).
fn backends() -> wgpu::Backends {
    (wgpu::Backends::VULKAN | wgpu::Backends::METAL | wgpu::Backends::DX12)
        & wgpu::Instance::enabled_backend_features()
}

fn instance() -> wgpu::Instance {
    wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends: backends(),
        ..wgpu::InstanceDescriptor::new_without_display_handle()
    })
}

fn enumerate() -> Vec<wgpu::Adapter> {
    if backends().is_empty() {
        return Vec::new();
    }
    pollster::block_on(instance().enumerate_adapters(backends()))
}

/// Every adapter of the compiled native backends, hardware and software, in the order the
/// drivers list them.
pub fn adapters() -> Vec<wgpu::AdapterInfo> {
    enumerate().iter().map(|a| a.get_info()).collect()
}

/// Preference order: discrete, integrated, virtual, other, then software (CPU).
fn rank(ty: wgpu::DeviceType) -> u8 {
    match ty {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    }
}

/// Whether the adapter runs on a GPU (see the module documentation).
pub fn is_hardware(info: &wgpu::AdapterInfo) -> bool {
    info.device_type != wgpu::DeviceType::Cpu
}

/// "name (driver driver_info, backend, device type)", e.g.
/// "llvmpipe (LLVM 15.0.6, 256 bits) (llvmpipe Mesa 22.3.6, Vulkan, Cpu)".
pub fn describe(info: &wgpu::AdapterInfo) -> String {
    let mut driver = info.driver.clone();
    if !info.driver_info.is_empty() {
        if !driver.is_empty() {
            driver.push(' ');
        }
        driver.push_str(&info.driver_info);
    }
    if driver.is_empty() {
        driver.push_str("unknown driver");
    }
    format!(
        "{} ({driver}, {:?}, {:?})",
        info.name, info.backend, info.device_type
    )
}

fn open(adapter: &wgpu::Adapter) -> Result<Gpu, OpenError> {
    let info = adapter.get_info();
    let limits = adapter.limits();
    let desc = wgpu::DeviceDescriptor {
        label: Some("laservs"),
        // 64-bit integers speed up the generator (see shader::Integers); optional.
        required_features: adapter.features() & wgpu::Features::SHADER_INT64,
        required_limits: limits.clone(),
        ..Default::default()
    };
    let (device, queue) =
        pollster::block_on(adapter.request_device(&desc)).map_err(|cause| OpenError {
            device: describe(&info),
            cause,
        })?;
    let limits = device.limits();
    Ok(Gpu {
        device,
        queue,
        info,
        limits,
    })
}

/// The best adapter with an open device: hardware first (discrete, integrated, virtual,
/// other), else software (lavapipe/llvmpipe). If the preferred adapter cannot open a device the
/// next one is tried.
///
/// `Ok(None)` only with [`Choice::Auto`] when there is no adapter at all (the caller falls back
/// to the CPU). An error when `Choice::Gpu` finds no adapter, or when adapters exist but none
/// could open a device (a broken driver should not be silently replaced by the CPU).
pub fn select(choice: Choice) -> Result<Option<Gpu>, GpuError> {
    let mut found = enumerate();
    if found.is_empty() {
        return match choice {
            Choice::Auto => Ok(None),
            Choice::Gpu => Err(GpuError::NoAdapter {
                backends: backends(),
            }),
        };
    }
    // Stable: among equals, the driver's order.
    found.sort_by_key(|a| rank(a.get_info().device_type));
    let mut failures = Vec::new();
    for adapter in &found {
        match open(adapter) {
            Ok(gpu) => return Ok(Some(gpu)),
            Err(e) => failures.push(e),
        }
    }
    Err(GpuError::NoDevice { failures })
}

/// Points `XDG_RUNTIME_DIR` at a private directory (per user, mode 0700) when it is unset or
/// not a directory: the Vulkan loader's window-system code, lavapipe's too, otherwise prints
/// "error: XDG_RUNTIME_DIR is invalid or not set" dozens of times, looking like laservs's own
/// errors, though laservs opens no window.
///
/// # Safety
///
/// It sets an environment variable (`std::env::set_var`): call it before any other thread
/// starts, first thing in `main`.
pub unsafe fn private_runtime_dir() {
    let usable = std::env::var_os("XDG_RUNTIME_DIR")
        .is_some_and(|d| !d.is_empty() && std::path::Path::new(&d).is_dir());
    if usable {
        return;
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::{DirBuilderExt, MetadataExt};
        let uid = std::fs::metadata("/proc/self").map_or(0, |m| m.uid());
        let dir = std::env::temp_dir().join(format!("laservs-runtime-{uid}"));
        // It may exist from an earlier run; it is used only if it is this user's directory.
        let _ = std::fs::DirBuilder::new().mode(0o700).create(&dir);
        let owned = std::fs::metadata(&dir).is_ok_and(|m| m.is_dir() && m.uid() == uid);
        if owned {
            // SAFETY: the caller guarantees that no other thread runs.
            unsafe { std::env::set_var("XDG_RUNTIME_DIR", &dir) };
        }
    }
}

/// The schema's name of a wgpu backend.
pub fn graphics_api(backend: wgpu::Backend) -> GraphicsApi {
    match backend {
        wgpu::Backend::Noop => GraphicsApi::Noop,
        wgpu::Backend::Vulkan => GraphicsApi::Vulkan,
        wgpu::Backend::Metal => GraphicsApi::Metal,
        wgpu::Backend::Dx12 => GraphicsApi::Dx12,
        wgpu::Backend::Gl => GraphicsApi::Gl,
        wgpu::Backend::BrowserWebGpu => GraphicsApi::BrowserWebGpu,
    }
}

/// The schema's name of a wgpu device type.
pub fn device_type(t: wgpu::DeviceType) -> DeviceType {
    match t {
        wgpu::DeviceType::Other => DeviceType::Other,
        wgpu::DeviceType::IntegratedGpu => DeviceType::IntegratedGpu,
        wgpu::DeviceType::DiscreteGpu => DeviceType::DiscreteGpu,
        wgpu::DeviceType::VirtualGpu => DeviceType::VirtualGpu,
        wgpu::DeviceType::Cpu => DeviceType::Cpu,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The summary names an adapter's backend and device type as wgpu's `Debug` does, the
    /// names that summaries written before the names were typed hold.
    #[test]
    fn adapter_names_are_wgpu_names() {
        use wgpu::{Backend as B, DeviceType as D};
        for b in [
            B::Noop,
            B::Vulkan,
            B::Metal,
            B::Dx12,
            B::Gl,
            B::BrowserWebGpu,
        ] {
            let name = serde_json::to_string(&graphics_api(b)).unwrap();
            assert_eq!(name, format!("\"{b:?}\""));
        }
        for d in [
            D::Other,
            D::IntegratedGpu,
            D::DiscreteGpu,
            D::VirtualGpu,
            D::Cpu,
        ] {
            let name = serde_json::to_string(&device_type(d)).unwrap();
            assert_eq!(name, format!("\"{d:?}\""));
        }
    }

    fn info(ty: wgpu::DeviceType, driver: &str, driver_info: &str) -> wgpu::AdapterInfo {
        let mut info = wgpu::AdapterInfo::new(ty, wgpu::Backend::Vulkan);
        info.name = "card".into();
        info.driver = driver.into();
        info.driver_info = driver_info.into();
        info
    }

    #[test]
    fn hardware_ranks_before_software() {
        use wgpu::DeviceType::*;
        let mut types = [Cpu, Other, VirtualGpu, IntegratedGpu, DiscreteGpu];
        types.sort_by_key(|t| rank(*t));
        assert_eq!(types, [DiscreteGpu, IntegratedGpu, VirtualGpu, Other, Cpu]);
        assert!(!is_hardware(&info(Cpu, "", "")));
        assert!(is_hardware(&info(IntegratedGpu, "", "")));
    }

    #[test]
    fn describe_names_driver_backend_and_type() {
        let i = info(wgpu::DeviceType::Cpu, "llvmpipe", "Mesa 22.3.6");
        assert_eq!(describe(&i), "card (llvmpipe Mesa 22.3.6, Vulkan, Cpu)");
        let i = info(wgpu::DeviceType::DiscreteGpu, "", "");
        assert_eq!(describe(&i), "card (unknown driver, Vulkan, DiscreteGpu)");
    }
}
