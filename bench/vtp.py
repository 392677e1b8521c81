"""Reading sable's .vtp files (binary arrays with UInt64 headers) for the bench scripts."""
import base64, re, struct


def read_particles(path):
    """Positions (x, y, z) and radii of a sable .vtp."""
    text = open(path).read()

    def array(pattern):
        raw = base64.b64decode(re.search(pattern + r'[^>]*format="binary"[^>]*>([^<]*)<', text).group(1).strip())
        (nbytes,) = struct.unpack("<Q", raw[:8])
        return struct.unpack(f"<{nbytes // 8}d", raw[8 : 8 + nbytes])

    xyz = array(r'<DataArray type="Float64" Name="Points"')
    radius = array(r'<DataArray type="Float64" Name="radius"')
    return [xyz[i : i + 3] for i in range(0, len(xyz), 3)], radius
