#!/usr/bin/env bash
# Cargo for the win64 target (x86_64-pc-windows-gnu), from Debian packages alone: rustup's
# Windows std would come from a host that is not a package registry, so this uses Debian's
# rustc-web/cargo-web (1.96) with RUSTC_BOOTSTRAP=1 and -Zbuild-std over rust-web-src, and
# mingw-w64 as linker, in a target directory of its own (target/win64: a different compiler
# from the rustup one first on PATH). Arguments go to cargo, e.g.
#   tools/win64-cargo.sh build --release -p fmu-battery
# Output: target/win64/x86_64-pc-windows-gnu/<profile>/. tools/setup.sh installs the packages.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
triple=x86_64-pc-windows-gnu

# fmi-sys runs bindgen for the target, and libclang needs its own resource headers
# (mm_malloc.h) for it: take them from the libclang bindgen loads (the newest one).
libclang=$(ls /usr/lib/x86_64-linux-gnu/libclang-[0-9]*.so 2>/dev/null | sort -V | tail -n 1)
[ -n "$libclang" ] || { echo "win64-cargo: no libclang (apt install libclang-dev)" >&2; exit 1; }
major=${libclang##*/libclang-}
major=${major%.so}
include=$(ls -d /usr/lib/llvm-"$major"/lib/clang/*/include 2>/dev/null | sort -V | tail -n 1)
[ -f "$include/mm_malloc.h" ] || { echo "win64-cargo: no resource headers of libclang $major (libclang-common-$major-dev)" >&2; exit 1; }

# Run from a cargo (evsim package) the environment names rustup's toolchain: clear that.
unset CARGO RUSTUP_TOOLCHAIN RUSTC_WRAPPER RUSTFLAGS CARGO_ENCODED_RUSTFLAGS
export RUSTC=/usr/bin/rustc RUSTC_BOOTSTRAP=1 CARGO_TARGET_DIR="$root/target/win64"
export CARGO_TARGET_X86_64_PC_WINDOWS_GNU_LINKER=x86_64-w64-mingw32-gcc
# mingw's ld stamps each DLL with the link time; zero, so that identical sources give
# identical DLLs (and archives).
export CARGO_TARGET_X86_64_PC_WINDOWS_GNU_RUSTFLAGS="-C link-arg=-Wl,--no-insert-timestamp"
export "BINDGEN_EXTRA_CLANG_ARGS_${triple//-/_}=-isystem $include"
cd "$root"
sub=$1
shift
exec /usr/bin/cargo "$sub" -Zbuild-std=std,panic_unwind --target "$triple" "$@"
