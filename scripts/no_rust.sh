# Sourced by check.sh and release.sh: `no_rust VENV CMD...` runs CMD so that nothing it runs can
# compile Rust. A Rust toolchain may sit anywhere on PATH (a distribution's in /usr/bin
# included), so rather than dropping PATH entries by name, VENV/no-rust comes first on PATH with
# `cargo`, `rustc` and `rustup` that refuse to run and leave a mark; `assert_no_rust_used`
# fails if anything called them.
no_rust() {
    local venv="$1"
    shift
    local dir
    dir="$(cd "$venv" && pwd)/no-rust"
    if [ ! -x "$dir/cargo" ]; then
        mkdir -p "$dir"
        for tool in cargo rustc rustup; do
            # pip asks `rustc --version` for its user agent: refused, not marked
            printf '#!/bin/sh\n[ "$*" = --version ] && exit 1\necho "%s called where no Rust may run: $*" >&2\necho "%s $*" >>"%s/called"\nexit 1\n' \
                "$tool" "$tool" "$dir" >"$dir/$tool"
            chmod +x "$dir/$tool"
        done
    fi
    env PATH="$dir:$(cd "$venv" && pwd)/bin:$PATH" CARGO="$dir/cargo" RUSTC="$dir/rustc" \
        CARGO_HOME=/nonexistent RUSTUP_HOME=/nonexistent "$@"
}

# Fails unless cargo and rustc on VENV's PATH are the refusing ones.
assert_no_rust() {
    local dir
    dir="$(cd "$1" && pwd)/no-rust"
    if [ "$(no_rust "$1" sh -c 'command -v cargo')" != "$dir/cargo" ] ||
        [ "$(no_rust "$1" sh -c 'command -v rustc')" != "$dir/rustc" ]; then
        echo "a Rust toolchain is still first on the venv's PATH" >&2
        return 1
    fi
}

# Fails if anything run by `no_rust VENV` called cargo, rustc or rustup.
assert_no_rust_used() {
    local called
    called="$(cd "$1" && pwd)/no-rust/called"
    if [ -s "$called" ]; then
        echo "Rust was called where none may run:" >&2
        cat "$called" >&2
        return 1
    fi
}
