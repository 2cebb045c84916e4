# Sourced by check.sh and release.sh: `no_rust VENV CMD...` runs CMD with VENV's bin first on
# PATH and every cargo or rustup directory removed, so nothing it runs can compile Rust.
no_rust() {
    local venv="$1"
    shift
    local path
    path="$(cd "$venv" && pwd)/bin:$(tr ':' '\n' <<<"$PATH" | grep -v -E 'cargo|rustup' | paste -sd: -)"
    env PATH="$path" CARGO_HOME=/nonexistent RUSTUP_HOME=/nonexistent "$@"
}

# Fails unless VENV's PATH really has no cargo and no rustc.
assert_no_rust() {
    if no_rust "$1" sh -c 'command -v cargo || command -v rustc'; then
        echo "a Rust toolchain is still on the venv's PATH" >&2
        return 1
    fi
}
