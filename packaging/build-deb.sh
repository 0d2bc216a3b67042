#!/usr/bin/env bash
# packaging/build-deb.sh [OUTDIR]: build facekiosk_<version>_<arch>.deb from this checkout.
#
# Exports the checkout (the files git tracks or would track, i.e. not ignored, as they are in the
# work tree: what a CMake build of the checkout sees; --head: the committed HEAD instead) to a scratch tree, copies packaging/debian/ to that tree's root, runs
# `dpkg-buildpackage -us -uc -b` there, then lintian on the result. The .deb, .buildinfo, .changes
# and lintian.txt land in OUTDIR (default: build-deb/ in the checkout).
#
# Needs the Build-Depends of packaging/debian/control plus dpkg-dev, debhelper, fakeroot and lintian
# (all in tools/apt-packages.txt). FACEKIOSK_JOBS sets the build's parallelism (default: nproc).
#
# --prebuilt BUILD_DIR: do not compile; package what `cmake --install BUILD_DIR` installs (a build
# of this checkout whose targets are all built, e.g. build/ after tools/dev.sh build). The rest of
# the package (unit, udev, sysusers, config, maintainer scripts) and the dh steps are the same.
set -euo pipefail

top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
from_head=no
prebuilt=
while [ $# -gt 0 ]; do
	case "$1" in
	--head) from_head=yes; shift ;;
	--prebuilt) prebuilt=$(realpath "${2:?--prebuilt needs a CMake build directory}"); shift 2 ;;
	*) break ;;
	esac
done
out=$(realpath -m "${1:-$top/build-deb}")
jobs=${FACEKIOSK_JOBS:-$(nproc)}
version=$(dpkg-parsechangelog -l "$top/packaging/debian/changelog" -S Version)
work=$(mktemp -d "${TMPDIR:-/tmp}/facekiosk-deb.XXXXXX")
trap 'rm -rf "$work"' EXIT
src=$work/facekiosk-$version

mkdir -p "$src" "$out"
if [ "$from_head" = yes ]; then
	git -C "$top" archive --format=tar HEAD | tar -x -C "$src"
else
	# Tracked and untracked-but-not-ignored files with their work-tree content.
	(cd "$top" && git ls-files -z --cached --others --exclude-standard | while IFS= read -r -d '' f; do
		[ -e "$f" ] && printf '%s\0' "$f"
	done | tar --null -T - -c -f -) | tar -x -C "$src"
fi
rm -rf "$src/debian"
cp -a "$top/packaging/debian" "$src/debian"

(cd "$src" && FACEKIOSK_PREBUILT=$prebuilt DEB_BUILD_OPTIONS="nocheck parallel=$jobs ${DEB_BUILD_OPTIONS:-}" \
	dpkg-buildpackage -us -uc -b)

rm -f "$out"/facekiosk_*.deb "$out"/facekiosk-dbgsym_*.deb "$out"/facekiosk_*.buildinfo "$out"/facekiosk_*.changes
mv "$work"/facekiosk_* "$out"/
mv "$work"/facekiosk-dbgsym_* "$out"/ 2>/dev/null || true
changes=$(ls "$out"/facekiosk_"${version}"_*.changes)

# Clean at the error and warning levels; overrides sit in debian/ with their reasons.
lintian --fail-on error,warning --display-info --info "$changes" | tee "$out/lintian.txt"
echo "build-deb.sh: $(ls "$out"/facekiosk_"${version}"_*.deb) (lintian: $out/lintian.txt)"
