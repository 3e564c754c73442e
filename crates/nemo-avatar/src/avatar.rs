//! Loading a skinned humanoid from glTF 2.0 (`.glb`, or `.gltf` with external `.bin` files):
//! the skin's joints with their bind transforms, and the skinned triangles with up to four
//! weights per vertex. No textures on the GPU: a base-colour texture (PNG) is sampled once per
//! vertex into a vertex colour, which is exact for the palette textures low-poly avatars use and
//! keeps the software renderer's fragment work to one colour per pixel.

use std::path::{Path, PathBuf};

use glam::{Mat4, Vec3, Vec4};

/// The name the generated mannequin goes by (it has no file).

/// A glTF file that cannot be used as an avatar.
#[derive(Debug, thiserror::Error)]
pub enum AvatarError {
    #[error("{path}: cannot read: {source}")]
    Read { path: PathBuf, source: std::io::Error },
    #[error("{path}: not a valid glTF 2.0 file: {message}")]
    Gltf { path: PathBuf, message: String },
    #[error("{path}: buffer {buffer}: cannot read {}: {source}", file.display())]
    Buffer { path: PathBuf, buffer: usize, file: PathBuf, source: std::io::Error },
    #[error("{path}: {message}")]
    Content { path: PathBuf, message: String },
}

/// One skinned vertex, in the mesh's bind space (glTF: Y up, metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SkinnedVertex {
    pub position_m: [f32; 3],
    pub normal: [f32; 3],
    /// Linear RGB.
    pub color: [f32; 3],
    /// Indices into [`AvatarSkeleton::joints`].
    pub joints: [u16; 4],
    /// Sum to 1.
    pub weights: [f32; 4],
}

/// One skin joint.
#[derive(Debug, Clone, PartialEq)]
pub struct AvatarJoint {
    pub name: String,
    /// The nearest ancestor node that is also a joint of this skin.
    pub parent: Option<usize>,
    /// `mesh_from_joint` at bind time: the inverse of the inverse bind matrix.
    pub mesh_from_joint_bind: Mat4,
    pub inverse_bind: Mat4,
    /// The glTF node index (VRM's humanoid tables name nodes).
    pub node: usize,
    /// The node's own local transform in the file (its parent node's space): what an engine's
    /// bone hierarchy holds at rest.
    pub rest_local: Mat4,
    /// The rest transform from `parent`'s frame to this node's parent node's frame — identity
    /// when the parent node is that joint, the non-joint nodes in between otherwise; for a
    /// joint with no joint ancestor, its parent node's global transform in the scene (an
    /// `Armature` node's axis change and scale). Posed locals are taken against it.
    pub above: Mat4,
}

/// The skin's joints, in the skin's order (vertex joint indices refer to it).
#[derive(Debug, Clone, PartialEq)]
pub struct AvatarSkeleton {
    pub joints: Vec<AvatarJoint>,
}

impl AvatarSkeleton {
    pub fn index_of_node(&self, node: usize) -> Option<usize> {
        self.joints.iter().position(|j| j.node == node)
    }
}

/// A humanoid as loaded: skeleton, triangles, and the file's raw JSON extensions (VRM's
/// humanoid bone table lives there).
#[derive(Debug, Clone)]
pub struct Avatar {
    pub path: PathBuf,
    pub skeleton: AvatarSkeleton,
    pub vertices: Vec<SkinnedVertex>,
    pub indices: Vec<u32>,
    /// `extensions` of the glTF root object, when present.
    pub root_extensions: Option<serde_json::Value>,
}

impl Avatar {
    /// Load a `.glb` or `.gltf` file.
    pub fn load(path: &Path) -> Result<Self, AvatarError> {
        let bytes = std::fs::read(path).map_err(|source| AvatarError::Read { path: path.to_path_buf(), source })?;
        Self::from_bytes(&bytes, path)
    }

    /// Parse glTF bytes; `path` names the file in errors and locates external buffers.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Self, AvatarError> {
        let gltf_err = |message: String| AvatarError::Gltf { path: path.to_path_buf(), message };
        let content = |message: String| AvatarError::Content { path: path.to_path_buf(), message };
        let json = raw_json(bytes).map_err(gltf_err)?;
        precheck(&json).map_err(gltf_err)?;
        // gltf-json 1.4 panics on some invalid files (one is caught above); a parser bug must
        // still be an error here, not a crash of the viewer.
        let parsed = std::panic::catch_unwind(|| gltf::Gltf::from_slice(bytes))
            .map_err(|_| gltf_err("the glTF parser failed on this file".into()))?;
        let gltf = parsed.map_err(|e| gltf_err(e.to_string()))?;
        let root_extensions = json.get("extensions").cloned();
        let document = &gltf.document;

        let mut buffers: Vec<Vec<u8>> = Vec::new();
        for buffer in document.buffers() {
            let data = match buffer.source() {
                gltf::buffer::Source::Bin => gltf.blob.clone().ok_or_else(|| {
                    content(format!("buffer {} refers to a GLB binary chunk that is absent", buffer.index()))
                })?,
                gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => {
                    return Err(content(format!(
                        "buffer {}: embedded data URIs are not supported; export as .glb",
                        buffer.index()
                    )));
                }
                gltf::buffer::Source::Uri(uri) => {
                    let file = path.parent().unwrap_or(Path::new(".")).join(uri);
                    std::fs::read(&file).map_err(|source| AvatarError::Buffer {
                        path: path.to_path_buf(),
                        buffer: buffer.index(),
                        file: file.clone(),
                        source,
                    })?
                }
            };
            if data.len() < buffer.length() {
                return Err(content(format!(
                    "buffer {} holds {} bytes, the file declares {}",
                    buffer.index(),
                    data.len(),
                    buffer.length()
                )));
            }
            buffers.push(data);
        }
        let get = |b: gltf::Buffer<'_>| buffers.get(b.index()).map(Vec::as_slice);
        let lengths: Vec<usize> = buffers.iter().map(Vec::len).collect();

        let Some(skin) = document.skins().next() else {
            return Err(content("no skin: an avatar needs a skinned mesh with a humanoid skeleton".into()));
        };
        let skeleton = skeleton_of(document, &skin, &get, &lengths).map_err(content)?;

        let mut vertices = Vec::new();
        let mut indices = Vec::new();
        for node in document.nodes() {
            let (Some(mesh), Some(node_skin)) = (node.mesh(), node.skin()) else { continue };
            if node_skin.index() != skin.index() {
                continue;
            }
            for primitive in mesh.primitives() {
                let where_ = format!("mesh {} primitive {}", mesh.index(), primitive.index());
                if primitive.mode() != gltf::mesh::Mode::Triangles {
                    continue;
                }
                append_primitive(&primitive, &get, &lengths, &skeleton, &skin, &mut vertices, &mut indices)
                    .map_err(|m| content(format!("{where_}: {m}")))?;
            }
        }
        Ok(Self { path: path.to_path_buf(), skeleton, vertices, indices, root_extensions })
    }

    /// Lowest and highest vertex positions in bind space (the skeleton's joints when there
    /// are no vertices).
    pub fn bounds_m(&self) -> (Vec3, Vec3) {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        let points: Vec<Vec3> = if self.vertices.is_empty() {
            self.skeleton.joints.iter().map(|j| j.mesh_from_joint_bind.w_axis.truncate()).collect()
        } else {
            self.vertices.iter().map(|v| Vec3::from_array(v.position_m)).collect()
        };
        for p in points {
            lo = lo.min(p);
            hi = hi.max(p);
        }
        (lo, hi)
    }
}

/// The file's JSON, parsed directly: for the root `extensions` (the `gltf` crate is built
/// without its extension features to keep the build small) and the pre-check. Strict JSON
/// (UTF-8, nothing after the value but the GLB chunk's padding), as glTF requires — `gltf`
/// alone accepted trailing bytes, which let a file slip past the pre-check (fuzzing).
fn raw_json(bytes: &[u8]) -> Result<serde_json::Value, String> {
    let json: &[u8] = if bytes.starts_with(b"glTF") {
        let cut = || "the GLB header or its JSON chunk is cut short".to_string();
        let length = bytes.get(12..16).and_then(|b| b.try_into().ok()).map(u32::from_le_bytes).ok_or_else(cut)?;
        bytes.get(20..20usize.saturating_add(length as usize)).ok_or_else(cut)?
    } else {
        bytes
    };
    serde_json::from_slice(json).map_err(|e| format!("the JSON is not valid: {e}"))
}

/// What gltf-json 1.4's validation indexes without checking: a primitive's `POSITION`
/// accessor (`root.accessors[i]` panics when `i` is out of range).
fn precheck(json: &serde_json::Value) -> Result<(), String> {
    let accessors = json.get("accessors").and_then(|a| a.as_array()).map_or(0, Vec::len);
    let meshes = json.get("meshes").and_then(|m| m.as_array()).map(Vec::as_slice).unwrap_or_default();
    for (m, mesh) in meshes.iter().enumerate() {
        let primitives = mesh.get("primitives").and_then(|p| p.as_array()).map(Vec::as_slice).unwrap_or_default();
        for (p, primitive) in primitives.iter().enumerate() {
            let Some(position) = primitive.get("attributes").and_then(|a| a.get("POSITION")) else { continue };
            if position.as_u64().is_none_or(|i| i >= accessors as u64) {
                return Err(format!(
                    "meshes[{m}].primitives[{p}].attributes.POSITION: accessor {position} does not exist ({accessors} accessors)"
                ));
            }
        }
    }
    Ok(())
}

/// The component types and shape glTF 2.0 allows for what the loader reads: the `gltf`
/// reader assumes them (`unreachable!` on any other component type, found by fuzzing).
fn check_kind(accessor: &gltf::Accessor<'_>, what: &str) -> Result<(), String> {
    use gltf::accessor::{DataType as T, Dimensions as D};
    let (types, dims): (&[T], D) = match what {
        "POSITION" | "NORMAL" => (&[T::F32], D::Vec3),
        "JOINTS_0" => (&[T::U8, T::U16], D::Vec4),
        "WEIGHTS_0" => (&[T::F32, T::U8, T::U16], D::Vec4),
        "TEXCOORD_0" => (&[T::F32, T::U8, T::U16], D::Vec2),
        "indices" => (&[T::U8, T::U16, T::U32], D::Scalar),
        "inverseBindMatrices" => (&[T::F32], D::Mat4),
        _ => return Ok(()),
    };
    if !types.contains(&accessor.data_type()) || accessor.dimensions() != dims {
        return Err(format!(
            "accessor {} is {:?} {:?}; glTF allows {types:?} {dims:?} here",
            accessor.index(),
            accessor.data_type(),
            accessor.dimensions()
        ));
    }
    Ok(())
}

/// An accessor the loader reads as `what` (a vertex attribute's name, `indices` or
/// `inverseBindMatrices`): its bytes inside its buffer view and the view inside its buffer
/// (the `gltf` reader returns nothing for one that is not, which would read as a missing
/// attribute), then its type ([`check_kind`]). Sparse accessors are refused (skinned avatars do
/// not use them).
fn check_accessor(accessor: &gltf::Accessor<'_>, what: &str, buffer_lengths: &[usize]) -> Result<(), String> {
    let a = accessor.index();
    if accessor.sparse().is_some() {
        return Err(format!("accessor {a} is sparse, which avatars' skinned attributes do not support"));
    }
    let Some(view) = accessor.view() else { return Ok(()) };
    let element = accessor.size();
    let stride = view.stride().unwrap_or(element);
    let needed = match accessor.count() {
        0 => Some(0),
        n => (n - 1)
            .checked_mul(stride)
            .and_then(|b| b.checked_add(element))
            .and_then(|b| b.checked_add(accessor.offset())),
    };
    if needed.is_none_or(|n| n > view.length()) {
        return Err(format!(
            "accessor {a}: {} elements of {element} bytes (stride {stride}) from byte {} do not fit buffer view {} ({} bytes)",
            accessor.count(),
            accessor.offset(),
            view.index(),
            view.length()
        ));
    }
    let buffer = view.buffer().index();
    let buffer_length = buffer_lengths.get(buffer).copied().unwrap_or(0);
    if view.offset().checked_add(view.length()).is_none_or(|end| end > buffer_length) {
        return Err(format!(
            "buffer view {}: bytes {}..{} lie past the end of buffer {buffer} ({buffer_length} bytes)",
            view.index(),
            view.offset(),
            view.offset().saturating_add(view.length())
        ));
    }
    check_kind(accessor, what)
}

fn skeleton_of<'a>(
    document: &gltf::Document,
    skin: &gltf::Skin<'_>,
    get: &(impl Fn(gltf::Buffer<'_>) -> Option<&'a [u8]> + Clone),
    buffer_lengths: &[usize],
) -> Result<AvatarSkeleton, String> {
    if let Some(ibm) = skin.inverse_bind_matrices() {
        check_accessor(&ibm, "inverseBindMatrices", buffer_lengths)
            .map_err(|m| format!("skin {}: {m}", skin.index()))?;
    }
    let node_count = document.nodes().len();
    let local: Vec<Mat4> = document.nodes().map(|n| Mat4::from_cols_array_2d(&n.transform().matrix())).collect();
    let mut parent_node = vec![None; node_count];
    for node in document.nodes() {
        for child in node.children() {
            parent_node[child.index()] = Some(node.index());
        }
    }
    // glTF requires a forest; a file whose children loop back would make every ancestor walk
    // below endless, so refuse it here (a walk longer than the node count has met a node twice).
    for start in 0..node_count {
        let (mut at, mut steps) = (parent_node[start], 0);
        while let Some(a) = at {
            steps += 1;
            if steps > node_count {
                return Err(format!("the node hierarchy has a cycle through node {start}"));
            }
            at = parent_node[a];
        }
    }
    let joint_nodes: Vec<gltf::Node<'_>> = skin.joints().collect();
    if joint_nodes.is_empty() {
        return Err(format!("skin {} has no joints", skin.index()));
    }
    let inverse_binds: Vec<Mat4> = match skin.reader(get.clone()).read_inverse_bind_matrices() {
        Some(iter) => iter.map(|m| Mat4::from_cols_array_2d(&m)).collect(),
        None => vec![Mat4::IDENTITY; joint_nodes.len()],
    };
    if inverse_binds.len() < joint_nodes.len() {
        return Err(format!(
            "skin {}: {} inverse bind matrices for {} joints",
            skin.index(),
            inverse_binds.len(),
            joint_nodes.len()
        ));
    }
    for (i, node) in joint_nodes.iter().enumerate() {
        if let Some(first) = joint_nodes[..i].iter().position(|n| n.index() == node.index()) {
            return Err(format!("skin {} lists node {} twice (joints {first} and {i})", skin.index(), node.index()));
        }
    }
    let skin_index_of_node = |node: usize| joint_nodes.iter().position(|n| n.index() == node);
    let mut raw: Vec<AvatarJoint> = Vec::with_capacity(joint_nodes.len());
    for (i, node) in joint_nodes.iter().enumerate() {
        let inverse_bind = inverse_binds[i];
        if !inverse_bind.is_finite() || inverse_bind.determinant().abs() < 1e-12 {
            return Err(format!(
                "skin {}: the inverse bind matrix of joint {i} is singular or not finite",
                skin.index()
            ));
        }
        let mut ancestor = parent_node[node.index()];
        let mut parent = None;
        // Built from the parent node upwards: `above = local[top] · … · local[parent node]`.
        let mut above = Mat4::IDENTITY;
        while let Some(a) = ancestor {
            if let Some(p) = skin_index_of_node(a) {
                parent = Some(p);
                break;
            }
            above = local[a] * above;
            ancestor = parent_node[a];
        }
        if !above.is_finite() || !local[node.index()].is_finite() {
            return Err(format!("skin {}: the node transforms above joint {i} are not finite", skin.index()));
        }
        raw.push(AvatarJoint {
            name: node.name().map(str::to_string).unwrap_or_else(|| format!("node{}", node.index())),
            parent,
            mesh_from_joint_bind: inverse_bind.inverse(),
            inverse_bind,
            node: node.index(),
            rest_local: local[node.index()],
            above,
        });
    }
    Ok(AvatarSkeleton { joints: raw })
}

fn append_primitive<'a>(
    primitive: &gltf::Primitive<'_>,
    get: &(impl Fn(gltf::Buffer<'_>) -> Option<&'a [u8]> + Clone),
    buffer_lengths: &[usize],
    skeleton: &AvatarSkeleton,
    skin: &gltf::Skin<'_>,
    vertices: &mut Vec<SkinnedVertex>,
    indices: &mut Vec<u32>,
) -> Result<(), String> {
    for (semantic, accessor) in primitive.attributes() {
        let name = semantic.to_string();
        check_accessor(&accessor, &name, buffer_lengths).map_err(|m| format!("{name}: {m}"))?;
    }
    if let Some(indices) = primitive.indices() {
        check_accessor(&indices, "indices", buffer_lengths).map_err(|m| format!("indices: {m}"))?;
    }
    let reader = primitive.reader(get.clone());
    let positions: Vec<[f32; 3]> = reader.read_positions().ok_or("no POSITION")?.collect();
    let normals: Vec<[f32; 3]> = match reader.read_normals() {
        Some(n) => n.collect(),
        None => vec![[0.0, 1.0, 0.0]; positions.len()],
    };
    let joints: Vec<[u16; 4]> = reader.read_joints(0).ok_or("no JOINTS_0: not skinned")?.into_u16().collect();
    let weights: Vec<[f32; 4]> = reader.read_weights(0).ok_or("no WEIGHTS_0: not skinned")?.into_f32().collect();
    let uvs: Option<Vec<[f32; 2]>> = reader.read_tex_coords(0).map(|t| t.into_f32().collect());
    if normals.len() != positions.len() || joints.len() != positions.len() || weights.len() != positions.len() {
        return Err("attribute counts differ".into());
    }
    let material = primitive.material();
    let pbr = material.pbr_metallic_roughness();
    let factor = Vec4::from_array(pbr.base_color_factor()).truncate();
    let texture = pbr.base_color_texture().and_then(|info| decode_png_texture(&info.texture(), get));
    let joint_count = skin.joints().len().min(skeleton.joints.len());
    let base = vertices.len() as u32;
    for i in 0..positions.len() {
        let p = Vec3::from_array(positions[i]);
        if !p.is_finite() || p.abs().max_element() > MAX_COORDINATE_M {
            return Err(format!(
                "vertex {i}: POSITION {:?} is not finite or beyond {MAX_COORDINATE_M} m",
                positions[i]
            ));
        }
        if let Some(k) = weights[i].iter().position(|w| !w.is_finite()) {
            return Err(format!("vertex {i}: weight {k} is not finite ({:?})", weights[i]));
        }
        let mut w = Vec4::from_array(weights[i]).max(Vec4::ZERO);
        for (k, &j) in joints[i].iter().enumerate() {
            if usize::from(j) >= joint_count {
                if w[k] > 0.0 {
                    return Err(format!("vertex {i} uses joint {j}; the skin has {joint_count}"));
                }
                w[k] = 0.0;
            }
        }
        let sum = w.element_sum();
        if !(sum > 1e-6) {
            return Err(format!("vertex {i} has no positive weight"));
        }
        let tex = match (&texture, &uvs) {
            (Some(t), Some(uv)) => t.sample(uv[i]),
            _ => Vec3::ONE,
        };
        vertices.push(SkinnedVertex {
            position_m: positions[i],
            normal: normals[i],
            color: (factor * tex).to_array(),
            joints: joints[i].map(|j| if usize::from(j) < joint_count { j } else { 0 }),
            weights: (w / sum).to_array(),
        });
    }
    match reader.read_indices() {
        Some(ix) => {
            let ix: Vec<u32> = ix.into_u32().collect();
            if let Some(bad) = ix.iter().find(|&&k| k as usize >= positions.len()) {
                return Err(format!("index {bad} beyond {} vertices", positions.len()));
            }
            indices.extend(ix.iter().map(|k| base + k));
        }
        None => indices.extend(base..base + positions.len() as u32),
    }
    Ok(())
}

/// The largest vertex coordinate an avatar may have: 10 km, far past any body in metres or
/// centimetres, short of what would overflow the renderer's matrices.
const MAX_COORDINATE_M: f32 = 1.0e4;

/// A decoded base-colour texture (linear RGB), for per-vertex sampling.
struct Texture {
    width: usize,
    height: usize,
    rgb_linear: Vec<Vec3>,
}

impl Texture {
    fn sample(&self, uv: [f32; 2]) -> Vec3 {
        // glTF's texture origin is the top-left; repeat wrapping.
        let x = (uv[0].rem_euclid(1.0) * self.width as f32) as usize;
        let y = (uv[1].rem_euclid(1.0) * self.height as f32) as usize;
        self.rgb_linear[y.min(self.height - 1) * self.width + x.min(self.width - 1)]
    }
}

fn srgb_to_linear(c: u8) -> f32 {
    let c = f32::from(c) / 255.0;
    if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
}

/// A PNG stored in a buffer view; other images (JPEG, external files) fall back to the
/// material's factor alone.
fn decode_png_texture<'a>(
    texture: &gltf::Texture<'_>,
    get: &(impl Fn(gltf::Buffer<'_>) -> Option<&'a [u8]> + Clone),
) -> Option<Texture> {
    let gltf::image::Source::View { view, mime_type } = texture.source().source() else { return None };
    if mime_type != "image/png" {
        return None;
    }
    let data = get(view.buffer())?.get(view.offset()..view.offset() + view.length())?;
    let mut decoder = png::Decoder::new(std::io::Cursor::new(data));
    decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = decoder.read_info().ok()?;
    let mut buf = vec![0; reader.output_buffer_size()?];
    let info = reader.next_frame(&mut buf).ok()?;
    let channels = info.color_type.samples();
    let (width, height) = (info.width as usize, info.height as usize);
    let mut rgb_linear = Vec::with_capacity(width * height);
    for px in buf[..info.buffer_size()].chunks_exact(channels) {
        let (r, g, b) = match channels {
            1 | 2 => (px[0], px[0], px[0]),
            _ => (px[0], px[1], px[2]),
        };
        rgb_linear.push(Vec3::new(srgb_to_linear(r), srgb_to_linear(g), srgb_to_linear(b)));
    }
    (rgb_linear.len() == width * height && width > 0 && height > 0).then_some(Texture { width, height, rgb_linear })
}
