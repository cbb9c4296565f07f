#!/usr/bin/env bash
# Shared set-up for scripts/test and scripts/run: checks the Rust toolchain and installs the
# Debian packages the project needs (apt-get when run as root, otherwise prints the command).
# Sourced, not run: `source scripts/setup.sh`.

# Debian packages the build and the tests need. ALSA headers (rodio plays through ALSA; the
# app runs without a sound card all the same) and libopus (Ogg Opus audio) are linked at build
# time. espeak-ng (text to speech, `dynafex say`) and PocketSphinx with its US English model (`dynafex lipsync`) are loaded at
# run time, so the crate builds without them; the tests and the app use them. Mesa's software Vulkan (lavapipe)
# gives the GPU tests an adapter on machines without a GPU. ffmpeg writes MP4 exports, and its
# ffprobe checks them in the tests.
DYNAFEX_DEB_PACKAGES=(libasound2-dev libopus-dev pkg-config libespeak-ng1 espeak-ng-data libpocketsphinx3 pocketsphinx-en-us mesa-vulkan-drivers libvulkan1 ffmpeg ${DYNAFEX_DEB_PACKAGES_EXTRA:-})

# Khronos glTF-Validator (npm), which tests/gltf_export.rs runs on every kind of GLB the
# project writes; installed under tools/gltf-check from its lock file.
dynafex_setup_gltf_validator() {
    local dir
    dir="$(dirname "${BASH_SOURCE[0]}")/../tools/gltf-check"
    [ -d "$dir/node_modules/gltf-validator" ] && return 0
    if ! command -v npm >/dev/null 2>&1; then
        if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
            apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq nodejs npm
        else
            echo "error: Node.js and npm are needed for the glTF checks. Run: sudo apt-get install -y nodejs npm" >&2
            return 1
        fi
    fi
    (cd "$dir" && npm ci --no-audit --no-fund --loglevel=error)
}

# three.js (npm `three`: GLTFLoader and AnimationMixer), which tests/threejs.rs runs headless in
# Node on an exported GLB; installed under tools/threejs-check from its lock file. It needs the
# npm that dynafex_setup_gltf_validator installs.
dynafex_setup_threejs() {
    local dir
    dir="$(dirname "${BASH_SOURCE[0]}")/../tools/threejs-check"
    [ -d "$dir/node_modules/three" ] && return 0
    dynafex_setup_gltf_validator || return 1
    (cd "$dir" && npm ci --no-audit --no-fund --loglevel=error)
}

dynafex_setup() {
    # Mesa wants a private runtime folder; without one it warns on every GPU test.
    if [ -z "${XDG_RUNTIME_DIR:-}" ] || [ ! -d "${XDG_RUNTIME_DIR}" ]; then
        XDG_RUNTIME_DIR="$(mktemp -d -t dynafex-xdg.XXXXXX)"
        chmod 700 "$XDG_RUNTIME_DIR"
        export XDG_RUNTIME_DIR
    fi
    if ! command -v cargo >/dev/null 2>&1; then
        echo "error: cargo is not on PATH. Install Rust 1.95 (rustup) and try again." >&2
        return 1
    fi
    local missing_components=()
    cargo fmt --version >/dev/null 2>&1 || missing_components+=(rustfmt)
    cargo clippy --version >/dev/null 2>&1 || missing_components+=(clippy)
    if [ ${#missing_components[@]} -gt 0 ]; then
        if command -v rustup >/dev/null 2>&1; then
            rustup component add "${missing_components[@]}"
        else
            echo "error: missing Rust components: ${missing_components[*]} (install them with rustup)" >&2
            return 1
        fi
    fi
    local missing=()
    local pkg
    for pkg in "${DYNAFEX_DEB_PACKAGES[@]}"; do
        dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
    done
    if [ ${#missing[@]} -gt 0 ]; then
        if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
            echo "installing Debian packages: ${missing[*]}"
            apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}"
        else
            echo "error: missing Debian packages. Run: sudo apt-get install -y ${missing[*]}" >&2
            return 1
        fi
    fi
    dynafex_setup_gltf_validator
    dynafex_setup_threejs
}
