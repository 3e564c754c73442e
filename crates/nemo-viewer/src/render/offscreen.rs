//! Rendering without a window or display: a wgpu device with no surface, a colour and a depth
//! texture, and a read-back buffer. On a machine without a GPU, Mesa's software adapters serve
//! (lavapipe for Vulkan, llvmpipe for GL); `WGPU_BACKEND=vulkan|gl` picks one. No adapter at all
//! is an error that says how to get one — never a silent skip.

use anyhow::{Context, Result, bail};

use super::{BACKGROUND, DEPTH_FORMAT, FrameData, SceneRenderer};

/// The offscreen colour format: sRGB, so the hardware encodes and PNGs look as on screen.
pub const OFFSCREEN_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;

/// A device and queue with the adapter's description.
#[derive(Debug)]
pub struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    /// "llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan)" and the like.
    pub adapter: String,
}

impl Gpu {
    /// The best adapter (`adapter::choose`) among those wgpu finds for the backends in
    /// `WGPU_BACKEND` (default: all built in).
    pub fn new() -> Result<Self> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::all());
        let adapters = pollster::block_on(instance.enumerate_adapters(backends));
        let Some(adapter) = super::adapter::choose(&adapters, None).cloned() else {
            bail!(
                "no GPU adapter: wgpu found no Vulkan or GL driver. Without a GPU install Mesa's software \
                 drivers (`bash scripts/setup.sh` does: mesa-vulkan-drivers libvulkan1 libegl1), or set \
                 WGPU_BACKEND=vulkan|gl to pick one"
            );
        };
        let info = adapter.get_info();
        let limits = wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits());
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("nemo-viewer offscreen"),
            required_limits: limits,
            ..Default::default()
        }))
        .with_context(|| format!("cannot open a device on {}", info.name))?;
        Ok(Self { device, queue, adapter: format!("{} ({:?}, {})", info.name, info.backend, info.driver_info) })
    }
}

/// A colour + depth target of a fixed size with its read-back buffer.
#[derive(Debug)]
pub struct OffscreenTarget {
    pub width: u32,
    pub height: u32,
    color: wgpu::Texture,
    color_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    readback: wgpu::Buffer,
    /// Row pitch of the read-back buffer: width × 4 rounded up to 256 bytes (wgpu's copy alignment).
    padded_row_bytes: u32,
}

impl OffscreenTarget {
    pub fn new(device: &wgpu::Device, width: u32, height: u32) -> Result<Self> {
        if width == 0 || height == 0 || width > 8192 || height > 8192 {
            bail!("image size {width}×{height} is outside 1..8192");
        }
        let size = wgpu::Extent3d { width, height, depth_or_array_layers: 1 };
        let texture = |label, format, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size,
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let color = texture(
            "offscreen colour",
            OFFSCREEN_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        );
        let depth = texture("offscreen depth", DEPTH_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT);
        let padded_row_bytes =
            (width * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("offscreen read-back"),
            size: u64::from(padded_row_bytes) * u64::from(height),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        Ok(Self {
            width,
            height,
            color_view: color.create_view(&Default::default()),
            depth_view: depth.create_view(&Default::default()),
            color,
            readback,
            padded_row_bytes,
        })
    }

    pub fn aspect(&self) -> f32 {
        self.width as f32 / self.height as f32
    }

    /// Draw one frame and wait until the GPU has finished it; with `read`, also copy it back
    /// and return RGBA8 rows (sRGB), top row first.
    pub fn render(
        &self,
        gpu: &Gpu,
        renderer: &mut SceneRenderer,
        frame: &FrameData,
        read: bool,
    ) -> Result<Option<Vec<u8>>> {
        renderer.prepare(&gpu.device, &gpu.queue, frame);
        let mut encoder =
            gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("offscreen") });
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("scene"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &self.color_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations { load: wgpu::LoadOp::Clear(BACKGROUND), store: wgpu::StoreOp::Store },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &self.depth_view,
                    depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Discard }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            renderer.draw(&mut pass);
        }
        if read {
            encoder.copy_texture_to_buffer(
                wgpu::TexelCopyTextureInfo {
                    texture: &self.color,
                    mip_level: 0,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::TexelCopyBufferInfo {
                    buffer: &self.readback,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(self.padded_row_bytes),
                        rows_per_image: Some(self.height),
                    },
                },
                wgpu::Extent3d { width: self.width, height: self.height, depth_or_array_layers: 1 },
            );
        }
        gpu.queue.submit([encoder.finish()]);
        if !read {
            gpu.device.poll(wgpu::PollType::wait_indefinitely()).context("waiting for the GPU")?;
            return Ok(None);
        }
        let slice = self.readback.slice(..);
        let (sender, receiver) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = sender.send(r);
        });
        gpu.device.poll(wgpu::PollType::wait_indefinitely()).context("waiting for the GPU")?;
        receiver.recv().context("the read-back never completed")?.context("mapping the read-back buffer")?;
        let mut rgba = Vec::with_capacity((self.width * self.height * 4) as usize);
        {
            let data = slice.get_mapped_range().context("reading the mapped buffer")?;
            for row in data.chunks_exact(self.padded_row_bytes as usize) {
                rgba.extend_from_slice(&row[..(self.width * 4) as usize]);
            }
        }
        self.readback.unmap();
        Ok(Some(rgba))
    }
}

/// Write RGBA8 rows as a PNG.
pub fn write_png(path: &std::path::Path, width: u32, height: u32, rgba: &[u8]) -> Result<()> {
    let file = std::fs::File::create(path).with_context(|| format!("cannot write {}", path.display()))?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), width, height);
    encoder.set_color(png::ColorType::Rgba);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
    let mut writer = encoder.write_header().with_context(|| format!("{}: PNG header", path.display()))?;
    writer.write_image_data(rgba).with_context(|| format!("{}: PNG data", path.display()))?;
    writer.finish().with_context(|| format!("{}: PNG end", path.display()))?;
    Ok(())
}
