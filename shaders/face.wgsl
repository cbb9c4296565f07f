// Drawing the face: a key, a fill and a rim light, with wrapped diffuse (light bleeding past the
// terminator as it does through skin) and a sharp specular on wet parts (eyes, lips, teeth).

struct Camera {
    view_proj: mat4x4<f32>,
    eye: vec4<f32>,
    background: vec4<f32>,
}

@group(0) @binding(0) var<uniform> camera: Camera;
// The colour texture (sRGB, so samples are linear); a white texel where there is none.
@group(1) @binding(0) var colour_texture: texture_2d<f32>;
@group(1) @binding(1) var colour_sampler: sampler;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    // rgb colour, a = shininess (0 skin .. 1 wet)
    @location(2) colour: vec4<f32>,
    @location(3) uv: vec2<f32>,
    // x = depth of the skin's lines here (0 none), y = where it lies across them
    @location(4) furrow: vec2<f32>,
}

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) colour: vec4<f32>,
    @location(3) uv: vec2<f32>,
    @location(4) furrow: vec2<f32>,
}

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = camera.view_proj * vec4<f32>(v.position, 1.0);
    out.world = v.position;
    out.normal = v.normal;
    out.colour = v.colour;
    out.uv = v.uv;
    out.furrow = v.furrow;
    return out;
}

fn wrap_diffuse(n: vec3<f32>, l: vec3<f32>, wrap: f32) -> f32 {
    return max((dot(n, l) + wrap) / (1.0 + wrap), 0.0);
}

@fragment
fn fs_main(f: VertexOut) -> @location(0) vec4<f32> {
    // Sampled before any branch, as derivatives (mip selection) need uniform control flow.
    let texel = textureSample(colour_texture, colour_sampler, f.uv).rgb;
    var n = normalize(f.normal);
    let view = normalize(camera.eye.xyz - f.world);
    if (dot(n, view) < 0.0) {
        n = -n; // inner surfaces (mouth cavity) face the camera from behind
    }
    let key = normalize(vec3<f32>(0.45, 0.55, 0.7));
    let fill = normalize(vec3<f32>(-0.6, 0.1, 0.6));
    let rim = normalize(vec3<f32>(0.0, 0.4, -0.9));
    // A line's groove each whole step across the lines, narrow, its depth from the FAPs
    // (worked out only where there are lines).
    var lined = 1.0;
    if (f.furrow.x > 0.0) {
        let c = 0.5 + 0.5 * cos(6.2831853 * f.furrow.y);
        let c2 = c * c;
        lined = 1.0 - 0.4 * f.furrow.x * c2 * c2 * c2;
    }
    let base = f.colour.rgb * texel * lined;
    var light = 0.18 * vec3<f32>(0.9, 0.95, 1.0);
    light = light + 0.85 * wrap_diffuse(n, key, 0.35) * vec3<f32>(1.0, 0.96, 0.9);
    light = light + 0.35 * wrap_diffuse(n, fill, 0.5) * vec3<f32>(0.8, 0.88, 1.0);
    let rim_term = pow(1.0 - max(dot(n, view), 0.0), 3.0) * max(dot(n, rim) + 0.6, 0.0);
    // Dark surfaces (the mouth's inside, hair) catch little of the rim light: the cavity seen
    // edge-on at the lip corners would otherwise glow.
    let catches_rim = min(1.0, 3.0 * dot(base, vec3<f32>(0.2126, 0.7152, 0.0722)));
    var colour = base * light + 0.25 * catches_rim * rim_term * vec3<f32>(1.0, 0.95, 0.9);
    let h = normalize(key + view);
    let shininess = mix(12.0, 90.0, f.colour.a);
    let spec = pow(max(dot(n, h), 0.0), shininess) * mix(0.06, 0.6, f.colour.a);
    colour = colour + spec * vec3<f32>(1.0, 1.0, 1.0);
    // sRGB-ish output from linear light.
    return vec4<f32>(pow(clamp(colour, vec3<f32>(0.0), vec3<f32>(1.0)), vec3<f32>(1.0 / 2.2)), 1.0);
}
