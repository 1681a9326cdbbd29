"""The one buffer of a glTF the lab's asset scripts make: views and accessors appended as the
data goes in, written out as a data URI."""

import base64
import struct


class Buffer:
    def __init__(self):
        self.bin, self.views, self.accessors = bytearray(), [], []

    def view(self, data):
        """Appends `data` (4-byte aligned) as a buffer view; returns its index."""
        while len(self.bin) % 4:
            self.bin.append(0)
        self.views.append({"buffer": 0, "byteOffset": len(self.bin), "byteLength": len(data)})
        self.bin.extend(data)
        return len(self.views) - 1

    def accessor(self, data, component, kind, count, extra=None):
        """An accessor over a new view of `data`; returns its index."""
        a = {"bufferView": self.view(data), "componentType": component, "type": kind, "count": count}
        self.accessors.append({**a, **(extra or {})})
        return len(self.accessors) - 1

    def floats(self, rows, kind, bounds=False):
        """A float accessor of `rows`, with its min and max where `bounds` (POSITION needs them)."""
        flat = [c for r in rows for c in r]
        extra = None
        if bounds:
            width = len(rows[0])
            extra = {"min": [min(r[k] for r in rows) for k in range(width)], "max": [max(r[k] for r in rows) for k in range(width)]}
        return self.accessor(struct.pack(f"<{len(flat)}f", *flat), 5126, kind, len(rows), extra)

    def json(self):
        """The document's `buffers`, `bufferViews` and `accessors`."""
        uri = "data:application/octet-stream;base64," + base64.b64encode(self.bin).decode()
        return {"accessors": self.accessors, "bufferViews": self.views, "buffers": [{"byteLength": len(self.bin), "uri": uri}]}
