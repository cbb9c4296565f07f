// FAP deformation of a face on the GPU: the same computation as FaceRig::deform on the CPU.
// Per vertex: rest position + sum of (weight x displacement of its FAP) over its influences, then
// the rotation of its rigid part about that part's pivot (an eyeball about its centre, the
// lower teeth and tongue about the jaw's hinge), then the head's rotation about its pivot.

struct Influence {
    fap: u32,
    weight: f32,
}

struct Frame {
    // Displacement per FAP (xyz; w unused).
    displacement: array<vec4<f32>, 68>,
    // Rows of the rigid parts' rotations and their pivots (xyz): two eyes, lower teeth, tongue.
    eye_rows: array<vec4<f32>, 12>,
    eye_centres: array<vec4<f32>, 4>,
    // Rows of the head rotation, and its pivot.
    head_rows: array<vec4<f32>, 3>,
    head_pivot: vec4<f32>,
    vertex_count: u32,
}

@group(0) @binding(0) var<storage, read> rest: array<vec4<f32>>;
@group(0) @binding(1) var<storage, read> offsets: array<u32>;
@group(0) @binding(2) var<storage, read> influences: array<Influence>;
@group(0) @binding(3) var<storage, read> eye_of_vertex: array<u32>;
@group(0) @binding(4) var<uniform> frame: Frame;
@group(0) @binding(5) var<storage, read_write> deformed: array<vec4<f32>>;

fn rotate(r0: vec4<f32>, r1: vec4<f32>, r2: vec4<f32>, p: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(dot(r0.xyz, p), dot(r1.xyz, p), dot(r2.xyz, p));
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let v = id.x;
    if (v >= frame.vertex_count) {
        return;
    }
    var p = rest[v].xyz;
    for (var k = offsets[v]; k < offsets[v + 1u]; k = k + 1u) {
        let inf = influences[k];
        p = p + inf.weight * frame.displacement[inf.fap].xyz;
    }
    let eye = eye_of_vertex[v];
    if (eye > 0u) {
        let e = eye - 1u;
        let c = frame.eye_centres[e].xyz;
        p = c + rotate(frame.eye_rows[3u * e], frame.eye_rows[3u * e + 1u], frame.eye_rows[3u * e + 2u], p - c);
    }
    let h = frame.head_pivot.xyz;
    p = h + rotate(frame.head_rows[0], frame.head_rows[1], frame.head_rows[2], p - h);
    deformed[v] = vec4<f32>(p, 1.0);
}
