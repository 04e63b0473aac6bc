#!/bin/sh
# Build the busybox initramfs that boots the test VM (tools/vm/vm-run).
#
#   tools/vm/mkinitramfs.sh OUT.cpio.gz [KVER]
#
# The image holds a static busybox, tools/vm/init and the kernel modules needed to mount the host over virtio-9p
# (virtio_pci, 9pnet_virtio, 9p and their dependencies, resolved from modules.dep, decompressed when the
# distribution ships them as .ko.xz / .ko.zst / .ko.gz, because busybox insmod loads plain ELF objects only).
# The CAN modules (vcan, can-raw) are loaded later from the host's module tree, which the VM sees through 9p.
set -eu

out=${1:?usage: mkinitramfs.sh OUT.cpio.gz [KVER]}
kver=${2:-$(ls /lib/modules | sort -V | tail -n 1)}
here=$(cd "$(dirname "$0")" && pwd)
moddir=/lib/modules/$kver
busybox=${BUSYBOX:-/bin/busybox}

[ -f "$moddir/modules.dep" ] || { echo "mkinitramfs: no $moddir/modules.dep" >&2; exit 1; }
[ -x "$busybox" ] || { echo "mkinitramfs: no static busybox at $busybox" >&2; exit 1; }
if ! file -L "$busybox" 2>/dev/null | grep -q 'statically linked' && ldd "$busybox" >/dev/null 2>&1; then
    echo "mkinitramfs: $busybox is dynamically linked (install busybox-static)" >&2; exit 1
fi

stage=$(mktemp -d)
trap 'rm -rf "$stage"' EXIT
mkdir -p "$stage/bin" "$stage/proc" "$stage/sys" "$stage/dev" "$stage/newroot" "$stage/lib/modules"
cp "$busybox" "$stage/bin/busybox"
cp "$here/init" "$stage/init"
chmod 0755 "$stage/init" "$stage/bin/busybox"

# modules.dep lists every module's dependencies, direct and indirect, the deepest last (modprobe loads them in
# reverse order): load each module's list reversed, then the module, skipping what is already in the order.
order=""
resolve() {
    line=$(grep -E "(^|/)$1\.ko(\.xz|\.zst|\.gz)?:" "$moddir/modules.dep" | head -n 1)
    [ -n "$line" ] || { echo "mkinitramfs: module $1 not in $moddir/modules.dep" >&2; exit 1; }
    rev=""
    for d in ${line#*:}; do rev="$d $rev"; done
    for path in $rev ${line%%:*}; do
        case " $order " in *" $path "*) ;; *) order="$order $path" ;; esac
    done
}
for m in virtio_pci 9pnet_virtio 9p; do resolve "$m"; done

: > "$stage/lib/modules/order"
for path in $order; do
    base=$(basename "$path")
    case "$base" in
        *.ko.xz) xz -dc "$moddir/$path" > "$stage/lib/modules/${base%.xz}"; base=${base%.xz} ;;
        *.ko.zst) zstd -qdc "$moddir/$path" > "$stage/lib/modules/${base%.zst}"; base=${base%.zst} ;;
        *.ko.gz) gzip -dc "$moddir/$path" > "$stage/lib/modules/${base%.gz}"; base=${base%.gz} ;;
        *) cp "$moddir/$path" "$stage/lib/modules/$base" ;;
    esac
    echo "$base" >> "$stage/lib/modules/order"
done

mkdir -p "$(dirname "$out")"
(cd "$stage" && find . | LC_ALL=C sort | "$busybox" cpio -o -H newc -R 0:0) | gzip -9 > "$out.tmp"
mv "$out.tmp" "$out"
echo "mkinitramfs: $out (kernel $kver, modules:$(tr '\n' ' ' < "$stage/lib/modules/order"))"
