"""An XDMF description of a format-2 results file, so that ParaView (or VisIt) opens it as
a point cloud with the stress fields.

One temporal collection over the dumps (each at its dump's time); in each, one uniform
grid per shape: the particles' global points (``points_global``, a polyvertex topology)
and, as point scalars, the components of every stored per-point field (``sigma_xx``,
``sigma_yy``, ``sigma_xy`` of ``sigma_global``, ``local_sigma_xx`` ... of ``sigma``,
``sigma_1``, ``sigma_2``, ``angle``, ``max_principal``), each a hyperslab (one column) of
the HDF5 dataset. The HDF5 file is referred to by its name, relative to the XDMF file:
keep the two side by side.
"""

from __future__ import annotations

import os
from xml.sax.saxutils import escape, quoteattr

import numpy as np

from .results import iter_groups

__all__ = ["xdmf_text", "xdmf_path"]

#: stored per-point field -> the scalar name of each column
COLUMNS = {"sigma_global": ("sigma_xx", "sigma_yy", "sigma_xy"),
           "sigma": ("local_sigma_xx", "local_sigma_yy", "local_sigma_xy"),
           "principal": ("sigma_1", "sigma_2"), "angle": ("angle",),
           "max_principal": ("max_principal",)}


def xdmf_path(h5_path) -> str:
    """``results.h5`` -> ``results.xdmf``."""
    return os.path.splitext(os.fspath(h5_path))[0] + ".xdmf"


def _number(dtype):
    dt = np.dtype(dtype)
    kind = {"f": "Float", "i": "Int", "u": "UInt"}[dt.kind]
    return f'NumberType="{kind}" Precision="{dt.itemsize}"'


def _hdf_item(h5_name, ds, indent):
    dims = " ".join(str(n) for n in ds.shape)
    return (f'{indent}<DataItem Dimensions="{dims}" {_number(ds.dtype)} Format="HDF">'
            f"{escape(h5_name)}:{escape(ds.name)}</DataItem>")


def _column(h5_name, ds, col, indent):
    """Column ``col`` of a (n, c) dataset (or the whole of an (n,) one) as a DataItem."""
    n = ds.shape[0]
    if ds.ndim == 1:
        return _hdf_item(h5_name, ds, indent)
    c = ds.shape[1]
    return "\n".join([
        f'{indent}<DataItem ItemType="HyperSlab" Dimensions="{n} 1" Type="HyperSlab">',
        f'{indent}  <DataItem Dimensions="3 2" Format="XML">0 {col} 1 1 {n} 1</DataItem>',
        _hdf_item(h5_name, ds, indent + "  "),
        f"{indent}</DataItem>"]) if c > 1 else _hdf_item(h5_name, ds, indent)


def xdmf_text(f, h5_name) -> str:
    """The XDMF document of the open format-2 results file ``f``, which the document calls
    ``h5_name`` (its file name, relative to the XDMF file)."""
    out = ['<?xml version="1.0" ?>', '<Xdmf Version="3.0">', "  <Domain>",
           '    <Grid Name="stress" GridType="Collection" CollectionType="Temporal">']
    times = f.attrs["times"]
    for k in range(len(f["dumps"])):
        dg = f[f"dumps/{k}"]
        out.append(f'      <Grid Name="dump {k}, step {int(dg.attrs["timestep"])}" '
                   'GridType="Collection" CollectionType="Spatial">')
        out.append(f'        <Time Value="{float(times[k])!r}"/>')
        for sg in iter_groups(f, k):
            g = sg.group
            pts = g["points_global"]
            n = pts.shape[0]
            out.append(f"        <Grid Name={quoteattr(sg.name)} GridType=\"Uniform\">")
            out.append(f'          <Topology TopologyType="Polyvertex" NumberOfElements="{n}" '
                       'NodesPerElement="1"/>')
            out.append('          <Geometry GeometryType="XY">')
            out.append(_hdf_item(h5_name, pts, "            "))
            out.append("          </Geometry>")
            for field, names in COLUMNS.items():
                if field not in g:
                    continue
                for col, name in enumerate(names):
                    out.append(f'          <Attribute Name="{name}" AttributeType="Scalar" '
                               'Center="Node">')
                    out.append(_column(h5_name, g[field], col, "            "))
                    out.append("          </Attribute>")
            out.append("        </Grid>")
        out.append("      </Grid>")
    out += ["    </Grid>", "  </Domain>", "</Xdmf>", ""]
    return "\n".join(out)
