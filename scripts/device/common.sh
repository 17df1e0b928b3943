# sourced by the device scripts: loaders, bundle, assets
T0=$(date +%s)
el() { echo $(( $(date +%s) - T0 )); }
for f in .gl/*.deb; do dpkg -x $f /; done; ldconfig
[ -f /usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json ] && export VK_DRIVER_FILES=/usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json
if [ ! -x /tmp/b/bin/himalaya ] || [ .devbin/bundle.tar.xz -nt /tmp/b/stamp ]; then
  rm -rf /tmp/b; mkdir -p /tmp/b && tar -C /tmp/b -xJf .devbin/bundle.tar.xz && touch /tmp/b/stamp
fi
mkdir -p /usr/share/assimp/models && [ -d /usr/share/assimp/models/glTF2 ] || tar -C /usr/share/assimp/models -xJf .devbin/content.tar.xz
export LD_LIBRARY_PATH=/tmp/b/lib HIMALAYA_ASSETS=/tmp/b/assets PYTHONUNBUFFERED=1
H=/tmp/b/bin/himalaya
D=/tmp/data
TR=${TR:-.devbin/training}
mkdir -p $D $OUT
