//! The 3D scene on wgpu: long-lived pipelines and buffers in [`SceneRenderer`] (built once per
//! avatar and target format), per-frame data in [`FrameData`] (camera, skinning matrices,
//! overlays, contact points), passed in each frame. The same renderer draws into egui's render
//! pass (the window, through a paint callback) and into an offscreen texture (`offscreen.rs`).

pub mod adapter;
pub mod camera;
pub mod offscreen;
pub mod overlay;

use glam::{Mat4, Vec3, Vec4};

pub use camera::OrbitCamera;
use nemo_avatar::avatar::{Avatar, SkinnedVertex};
pub use overlay::{Overlay, OverlayVertex};

/// The most skin joints the shader's uniform block holds (256 × 64 B = 16 KiB).
pub const MAX_JOINTS: usize = 256;
/// Contact-shading points.
pub const MAX_CONTACTS: usize = 8;
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Half the floor's side [m]: it fades out before the horizon, so far floor costs nothing.
pub const FLOOR_HALF_SIZE_M: f32 = 12.0;

/// The `Scene` uniform block of `scene.wgsl`, field by field (std140: every member 16-byte
/// aligned; no implicit padding because every member is a vec4 or a mat4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneUniform {
    pub clip_from_world: Mat4,
    /// xyz: eye [m]; w: 1 when the shader must encode sRGB (non-sRGB target).
    pub eye_m_and_encode: Vec4,
    /// xyz: towards the key light; w: one pixel's angle [rad], for the floor grid's filtering.
    pub light_dir_and_pixel_angle: Vec4,
    /// x, z of the floor centre [m]; half size [m]; contacts in use.
    pub floor_center_half_size_count: Vec4,
    /// x, z [m], radius [m], strength.
    pub contacts: [Vec4; MAX_CONTACTS],
}

impl SceneUniform {
    pub const SIZE_BYTES: usize = 64 + 16 * 3 + 16 * MAX_CONTACTS;

    fn to_words(self) -> Vec<f32> {
        let mut w = Vec::with_capacity(Self::SIZE_BYTES / 4);
        w.extend_from_slice(&self.clip_from_world.to_cols_array());
        w.extend_from_slice(&self.eye_m_and_encode.to_array());
        w.extend_from_slice(&self.light_dir_and_pixel_angle.to_array());
        w.extend_from_slice(&self.floor_center_half_size_count.to_array());
        for c in self.contacts {
            w.extend_from_slice(&c.to_array());
        }
        w
    }
}

/// What changes every frame.
#[derive(Debug, Clone, Default)]
pub struct FrameData {
    pub clip_from_world: Mat4,
    pub eye_m: Vec3,
    /// `world_from_joint · inverse_bind` per skin joint; empty hides the avatar.
    pub skinning: Vec<Mat4>,
    pub overlay: Overlay,
    /// Floor points under the body (feet, pelvis) with radius and strength, for contact shading.
    pub contacts: Vec<Vec4>,
    pub floor_center_m: Vec3,
    /// Vertical field of view / image height [rad].
    pub pixel_angle_rad: f32,
}

/// Bytes of one vertex in the mesh buffer: position (12), normal (12), colour (12), joints
/// (4 × u16 = 8), weights (16) — 60, every attribute 4-byte aligned as wgpu requires.
pub const MESH_VERTEX_BYTES: u64 = 60;

fn mesh_vertex_bytes(vertices: &[SkinnedVertex]) -> Vec<u8> {
    let mut out = Vec::with_capacity(vertices.len() * MESH_VERTEX_BYTES as usize);
    for v in vertices {
        for f in v.position_m.iter().chain(&v.normal).chain(&v.color) {
            out.extend_from_slice(&f.to_le_bytes());
        }
        for j in v.joints {
            out.extend_from_slice(&j.to_le_bytes());
        }
        for w in v.weights {
            out.extend_from_slice(&w.to_le_bytes());
        }
    }
    out
}

/// Pipelines and buffers that live as long as the avatar and the target format.
#[derive(Debug)]
pub struct SceneRenderer {
    mesh: wgpu::RenderPipeline,
    floor: wgpu::RenderPipeline,
    overlay: wgpu::RenderPipeline,
    scene_buffer: wgpu::Buffer,
    scene_group: wgpu::BindGroup,
    skin_buffer: wgpu::Buffer,
    skin_group: wgpu::BindGroup,
    vertex_buffer: wgpu::Buffer,
    index_buffer: wgpu::Buffer,
    index_count: u32,
    overlay_buffer: wgpu::Buffer,
    overlay_capacity_vertices: u64,
    overlay_vertices: u32,
    show_avatar: bool,
    encode_srgb: bool,
    pub joint_count: usize,
}

impl SceneRenderer {
    /// Build for `avatar` drawing into `color_format` with a [`DEPTH_FORMAT`] depth buffer.
    pub fn new(device: &wgpu::Device, color_format: wgpu::TextureFormat, avatar: &Avatar) -> anyhow::Result<Self> {
        use wgpu::util::DeviceExt;
        anyhow::ensure!(
            avatar.skeleton.joints.len() <= MAX_JOINTS,
            "{}: {} skin joints, the renderer holds {MAX_JOINTS}",
            avatar.path.display(),
            avatar.skeleton.joints.len()
        );
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("nemo-viewer scene"),
            source: wgpu::ShaderSource::Wgsl(include_str!("scene.wgsl").into()),
        });
        let uniform_layout = |label, visibility| {
            device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some(label),
                entries: &[wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                }],
            })
        };
        let scene_layout = uniform_layout("scene", wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT);
        let skin_layout = uniform_layout("skin", wgpu::ShaderStages::VERTEX);
        let scene_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("scene uniform"),
            size: SceneUniform::SIZE_BYTES as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let skin_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("skin uniform"),
            size: (MAX_JOINTS * 64) as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let group = |layout: &wgpu::BindGroupLayout, buffer: &wgpu::Buffer| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: None,
                layout,
                entries: &[wgpu::BindGroupEntry { binding: 0, resource: buffer.as_entire_binding() }],
            })
        };
        let scene_group = group(&scene_layout, &scene_buffer);
        let skin_group = group(&skin_layout, &skin_buffer);
        let scene_only = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("scene only"),
            bind_group_layouts: &[Some(&scene_layout)],
            immediate_size: 0,
        });
        let scene_and_skin = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("scene and skin"),
            bind_group_layouts: &[Some(&scene_layout), Some(&skin_layout)],
            immediate_size: 0,
        });
        let depth = |write: bool, compare| {
            Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(write),
                depth_compare: Some(compare),
                stencil: wgpu::StencilState::default(),
                bias: wgpu::DepthBiasState::default(),
            })
        };
        let mesh_attributes = wgpu::vertex_attr_array![
            0 => Float32x3, 1 => Float32x3, 2 => Float32x3, 3 => Uint16x4, 4 => Float32x4
        ];
        let overlay_attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x4];
        let pipeline = |label,
                        layout: &wgpu::PipelineLayout,
                        vs,
                        fs,
                        buffers: &[Option<wgpu::VertexBufferLayout<'_>>],
                        depth_stencil,
                        blend,
                        cull| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers,
                },
                primitive: wgpu::PrimitiveState {
                    topology: wgpu::PrimitiveTopology::TriangleList,
                    cull_mode: cull,
                    ..Default::default()
                },
                depth_stencil,
                multisample: wgpu::MultisampleState::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: color_format,
                        blend,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let mesh = pipeline(
            "skinned mesh",
            &scene_and_skin,
            "vs_mesh",
            "fs_mesh",
            &[Some(wgpu::VertexBufferLayout {
                array_stride: MESH_VERTEX_BYTES,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &mesh_attributes,
            })],
            depth(true, wgpu::CompareFunction::Less),
            None,
            // Glb exporters disagree on winding for mirrored parts: draw both sides.
            None,
        );
        let floor = pipeline(
            "floor",
            &scene_only,
            "vs_floor",
            "fs_floor",
            &[],
            depth(true, wgpu::CompareFunction::Less),
            None,
            None,
        );
        // Overlays draw on top of everything (x-ray), blended.
        let overlay = pipeline(
            "overlay",
            &scene_only,
            "vs_overlay",
            "fs_overlay",
            &[Some(wgpu::VertexBufferLayout {
                array_stride: OverlayVertex::BYTES,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &overlay_attributes,
            })],
            depth(false, wgpu::CompareFunction::Always),
            Some(wgpu::BlendState::ALPHA_BLENDING),
            None,
        );
        let vertex_bytes = mesh_vertex_bytes(&avatar.vertices);
        let vertex_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("avatar vertices"),
            contents: if vertex_bytes.is_empty() { &[0; MESH_VERTEX_BYTES as usize] } else { &vertex_bytes },
            usage: wgpu::BufferUsages::VERTEX,
        });
        let indices: &[u32] = if avatar.indices.is_empty() { &[0, 0, 0] } else { &avatar.indices };
        let index_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("avatar indices"),
            contents: bytemuck::cast_slice(indices),
            usage: wgpu::BufferUsages::INDEX,
        });
        let overlay_capacity_vertices = 4096;
        let overlay_buffer = Self::overlay_buffer(device, overlay_capacity_vertices);
        Ok(Self {
            mesh,
            floor,
            overlay,
            scene_buffer,
            scene_group,
            skin_buffer,
            skin_group,
            vertex_buffer,
            index_buffer,
            index_count: avatar.indices.len() as u32,
            overlay_buffer,
            overlay_capacity_vertices,
            overlay_vertices: 0,
            show_avatar: false,
            encode_srgb: !color_format.is_srgb(),
            joint_count: avatar.skeleton.joints.len(),
        })
    }

    fn overlay_buffer(device: &wgpu::Device, vertices: u64) -> wgpu::Buffer {
        device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("overlay vertices"),
            size: vertices * OverlayVertex::BYTES,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    }

    /// Upload one frame's data (the buffers are reused; the overlay's grows when needed).
    pub fn prepare(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, frame: &FrameData) {
        let light = Vec3::new(0.4, 0.8, 0.45).normalize();
        let mut contacts = [Vec4::ZERO; MAX_CONTACTS];
        for (slot, c) in contacts.iter_mut().zip(&frame.contacts) {
            *slot = *c;
        }
        let uniform = SceneUniform {
            clip_from_world: frame.clip_from_world,
            eye_m_and_encode: frame.eye_m.extend(if self.encode_srgb { 1.0 } else { 0.0 }),
            light_dir_and_pixel_angle: light.extend(frame.pixel_angle_rad),
            floor_center_half_size_count: Vec4::new(
                frame.floor_center_m.x,
                frame.floor_center_m.z,
                FLOOR_HALF_SIZE_M,
                frame.contacts.len().min(MAX_CONTACTS) as f32,
            ),
            contacts,
        };
        queue.write_buffer(&self.scene_buffer, 0, bytemuck::cast_slice(&uniform.to_words()));
        self.show_avatar = !frame.skinning.is_empty() && self.index_count > 0;
        if self.show_avatar {
            let n = frame.skinning.len().min(MAX_JOINTS);
            let words: Vec<f32> = frame.skinning[..n].iter().flat_map(|m| m.to_cols_array()).collect();
            queue.write_buffer(&self.skin_buffer, 0, bytemuck::cast_slice(&words));
        }
        let vertices = frame.overlay.vertices.len() as u64;
        if vertices > self.overlay_capacity_vertices {
            self.overlay_capacity_vertices = vertices.next_power_of_two();
            self.overlay_buffer = Self::overlay_buffer(device, self.overlay_capacity_vertices);
        }
        if vertices > 0 {
            queue.write_buffer(&self.overlay_buffer, 0, &frame.overlay.to_bytes());
        }
        self.overlay_vertices = vertices as u32;
    }

    /// Record the draws into a pass whose attachments are the target format and [`DEPTH_FORMAT`].
    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>) {
        pass.set_bind_group(0, &self.scene_group, &[]);
        pass.set_pipeline(&self.floor);
        pass.draw(0..6, 0..1);
        if self.show_avatar {
            pass.set_pipeline(&self.mesh);
            pass.set_bind_group(1, &self.skin_group, &[]);
            pass.set_vertex_buffer(0, self.vertex_buffer.slice(..));
            pass.set_index_buffer(self.index_buffer.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..self.index_count, 0, 0..1);
        }
        if self.overlay_vertices > 0 {
            pass.set_pipeline(&self.overlay);
            pass.set_vertex_buffer(
                0,
                self.overlay_buffer.slice(..u64::from(self.overlay_vertices) * OverlayVertex::BYTES),
            );
            pass.draw(0..self.overlay_vertices, 0..1);
        }
    }
}

/// The background colour (linear), shared by the offscreen clear and the window.
pub const BACKGROUND: wgpu::Color = wgpu::Color { r: 0.16, g: 0.17, b: 0.20, a: 1.0 };
