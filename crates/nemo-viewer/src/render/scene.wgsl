// The viewer's scene: a skinned avatar, a floor with a grid and contact shading, and overlays
// (stick figures, hand targets, the headset frustum). One uniform block for the camera and the
// lights, one for the skin's joint matrices. Colours are computed in linear RGB; when the target
// is not an sRGB format (egui's window surfaces usually are not) the shader encodes them itself.

struct Scene {
    clip_from_world: mat4x4<f32>,
    // xyz: eye position [m]; w: 1 when the shader must encode sRGB.
    eye_m: vec4<f32>,
    // xyz: unit direction towards the key light; w: one pixel's angle [rad] (floor grid AA).
    light_dir: vec4<f32>,
    // xy: floor centre (x, z) [m]; z: half size [m]; w: contacts in use.
    floor: vec4<f32>,
    // Contact shading: x, z of a point on the floor [m], radius [m], strength in [0, 1].
    contacts: array<vec4<f32>, 8>,
}

@group(0) @binding(0) var<uniform> scene: Scene;

// 256 joints × 64 bytes = the 16 KiB every adapter offers for a uniform binding.
struct Skin {
    joints: array<mat4x4<f32>, 256>,
}

@group(1) @binding(0) var<uniform> skin: Skin;

fn encode(linear: vec3<f32>) -> vec3<f32> {
    if scene.eye_m.w < 0.5 {
        return linear;
    }
    let lo = linear * 12.92;
    let hi = 1.055 * pow(max(linear, vec3<f32>(0.0)), vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(hi, lo, linear <= vec3<f32>(0.0031308));
}

struct MeshIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec3<f32>,
    @location(3) joints: vec4<u32>,
    @location(4) weights: vec4<f32>,
}

struct MeshOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world_m: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec3<f32>,
}

@vertex
fn vs_mesh(v: MeshIn) -> MeshOut {
    let m = skin.joints[v.joints.x] * v.weights.x + skin.joints[v.joints.y] * v.weights.y
        + skin.joints[v.joints.z] * v.weights.z + skin.joints[v.joints.w] * v.weights.w;
    let world = m * vec4<f32>(v.position, 1.0);
    // The blend of rotations × uniform scales: its 3×3 turns normals like the inverse
    // transpose would, up to length, which the fragment stage normalises away.
    let n = (m * vec4<f32>(v.normal, 0.0)).xyz;
    var out: MeshOut;
    out.clip = scene.clip_from_world * world;
    out.world_m = world.xyz;
    out.normal = n;
    out.color = v.color;
    return out;
}

@fragment
fn fs_mesh(v: MeshOut) -> @location(0) vec4<f32> {
    let n = normalize(v.normal);
    let l = scene.light_dir.xyz;
    let view = normalize(scene.eye_m.xyz - v.world_m);
    let key = max(dot(n, l), 0.0);
    // Hemisphere ambient: sky from above, floor bounce from below.
    let ambient = mix(vec3<f32>(0.22, 0.20, 0.19), vec3<f32>(0.42, 0.46, 0.55), 0.5 + 0.5 * n.y);
    let facing = 1.0 - max(dot(n, view), 0.0);
    let rim = facing * facing * facing * 0.25;
    let lit = v.color * (ambient + 0.85 * key * vec3<f32>(1.0, 0.97, 0.92)) + vec3<f32>(rim);
    return vec4<f32>(encode(lit), 1.0);
}

struct FloorOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world_m: vec3<f32>,
}

@vertex
fn vs_floor(@builtin(vertex_index) i: u32) -> FloorOut {
    // Two triangles covering the floor square around its centre.
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
    );
    let c = corners[i] * scene.floor.z + scene.floor.xy;
    var out: FloorOut;
    out.world_m = vec3<f32>(c.x, 0.0, c.y);
    out.clip = scene.clip_from_world * vec4<f32>(out.world_m, 1.0);
    return out;
}

fn grid_line(coord: vec2<f32>, footprint: f32) -> f32 {
    let d = abs(fract(coord - 0.5) - 0.5) / footprint;
    return 1.0 - min(min(d.x, d.y), 1.0);
}

@fragment
fn fs_floor(v: FloorOut) -> @location(0) vec4<f32> {
    // Written for a software rasteriser, where this runs for half the screen: no derivatives
    // (fwidth tripled the floor's cost on llvmpipe) — a pixel's footprint on the floor follows
    // from its distance and the viewing angle; a polynomial falloff instead of exp; the
    // contacts only near the body.
    let p = v.world_m.xz;
    let to_eye = scene.eye_m.xyz - v.world_m;
    let dist = length(to_eye);
    let footprint_m = dist * scene.light_dir.w / max(abs(to_eye.y) / dist, 0.08);
    var color = vec3<f32>(0.30, 0.31, 0.33);
    color = mix(color, vec3<f32>(0.40, 0.41, 0.44), grid_line(p * 4.0, footprint_m * 4.0) * 0.5);
    color = mix(color, vec3<f32>(0.55, 0.56, 0.60), grid_line(p, footprint_m));
    var shade = 0.0;
    let near_body = p - scene.contacts[4].xy;
    if dot(near_body, near_body) < 2.25 {
        for (var k = 0u; k < 5u; k = k + 1u) {
            let c = scene.contacts[k];
            let d = p - c.xy;
            let f = max(1.0 - dot(d, d) / max(c.z * c.z, 1e-6), 0.0);
            shade = shade + c.w * f * f;
        }
    }
    color = color * (1.0 - 0.75 * min(shade, 1.0));
    // Fade into the background towards the floor's edge.
    let r = length(p - scene.floor.xy) / scene.floor.z;
    let bg = vec3<f32>(0.16, 0.17, 0.20);
    color = mix(color, bg, smoothstep(0.55, 1.0, r));
    return vec4<f32>(encode(color), 1.0);
}

struct OverlayIn {
    @location(0) position: vec3<f32>,
    @location(1) color: vec4<f32>,
}

struct OverlayOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec4<f32>,
}

@vertex
fn vs_overlay(v: OverlayIn) -> OverlayOut {
    var out: OverlayOut;
    out.clip = scene.clip_from_world * vec4<f32>(v.position, 1.0);
    out.color = v.color;
    return out;
}

@fragment
fn fs_overlay(v: OverlayOut) -> @location(0) vec4<f32> {
    return vec4<f32>(encode(v.color.rgb), v.color.a);
}
