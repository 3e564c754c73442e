//! Which GPU adapter draws. wgpu's own pick takes Vulkan first; on a machine without a GPU that
//! is Mesa's lavapipe, which drew this scene 5–10 % slower than Mesa's llvmpipe GL rasteriser
//! (BENCHMARKS.md, "Viewer") — so among software adapters GL comes first. Any hardware adapter
//! beats any software one, and among hardware the native APIs beat GL. `WGPU_BACKEND` still
//! decides which backends are enumerated at all.

/// Higher is better: hardware class first, then the backend.
pub fn rank(info: &wgpu::AdapterInfo) -> (u8, u8) {
    let class = match info.device_type {
        wgpu::DeviceType::DiscreteGpu => 4,
        wgpu::DeviceType::IntegratedGpu => 3,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 1,
        wgpu::DeviceType::Cpu => 0,
    };
    let software = info.device_type == wgpu::DeviceType::Cpu;
    let backend = match (info.backend, software) {
        (wgpu::Backend::Gl, true) => 1,
        (wgpu::Backend::Gl, false) => 0,
        (_, true) => 0,
        (_, false) => 1,
    };
    (class, backend)
}

/// The best of `adapters` that can present to `surface` (when there is one); the first listed
/// wins a tie, as in wgpu's own order.
pub fn choose<'a>(adapters: &'a [wgpu::Adapter], surface: Option<&wgpu::Surface<'_>>) -> Option<&'a wgpu::Adapter> {
    let mut best: Option<(&wgpu::Adapter, (u8, u8))> = None;
    for adapter in adapters {
        if surface.is_some_and(|s| !adapter.is_surface_supported(s)) {
            continue;
        }
        let r = rank(&adapter.get_info());
        if best.is_none_or(|(_, b)| r > b) {
            best = Some((adapter, r));
        }
    }
    best.map(|(a, _)| a)
}

/// A one-line description of every adapter, for the error when none will do.
pub fn describe(adapters: &[wgpu::Adapter]) -> String {
    if adapters.is_empty() {
        return "none".into();
    }
    let names: Vec<String> = adapters
        .iter()
        .map(|a| {
            let i = a.get_info();
            format!("{} ({:?}, {:?})", i.name, i.backend, i.device_type)
        })
        .collect();
    names.join("; ")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info(device_type: wgpu::DeviceType, backend: wgpu::Backend) -> wgpu::AdapterInfo {
        wgpu::AdapterInfo::new(device_type, backend)
    }

    #[test]
    fn software_prefers_gl_hardware_prefers_native_and_hardware_beats_software() {
        use wgpu::{Backend::*, DeviceType::*};
        assert!(rank(&info(Cpu, Gl)) > rank(&info(Cpu, Vulkan)));
        assert!(rank(&info(DiscreteGpu, Vulkan)) > rank(&info(DiscreteGpu, Gl)));
        assert!(rank(&info(IntegratedGpu, Gl)) > rank(&info(Cpu, Gl)));
        assert!(rank(&info(DiscreteGpu, Gl)) > rank(&info(IntegratedGpu, Vulkan)));
    }
}
