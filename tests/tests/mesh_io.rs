//! Mesh import and export (`viscera::io`) against independent facts: hand-written
//! sample files of known geometry (a unit cube split into 5 or 6 tets, an
//! octahedron), generated binary files, malformed inputs with the line or byte that
//! is wrong, and write → read round trips.

use glam::Vec3;
use std::path::{Path, PathBuf};
use viscera::geometry::{procedural, TetMesh, TriMesh};
use viscera::io::{
    load_mesh, parse_gmsh, parse_mesh, parse_obj, parse_stl, parse_tetgen, parse_vtk, save_mesh,
    write_gmsh22, write_obj, write_stl_ascii, write_stl_binary, write_tetgen,
    write_vtk_unstructured, ImportOptions, Location, MeshError, MeshFile, MeshFormat, MeshInfo,
};

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data/meshes/");

fn sample(name: &str) -> PathBuf {
    Path::new(DATA).join(name)
}

fn opts() -> ImportOptions {
    ImportOptions::default()
}

fn load(name: &str) -> MeshFile {
    load_mesh(&sample(name), &opts()).unwrap_or_else(|e| panic!("{e}"))
}

fn skipped(m: &MeshFile) -> Vec<(&str, usize)> {
    m.skipped.iter().map(|(s, n)| (s.as_str(), *n)).collect()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-6 * b.abs().max(1e-12)
}

/// The error of `r`, checked to be at `at` and to mention `needle`.
#[track_caller]
fn fails_at(r: Result<MeshFile, MeshError>, at: Location, needle: &str) -> MeshError {
    let e = match r {
        Ok(m) => panic!(
            "expected an error at {at:?}, got a mesh of {} nodes",
            m.positions.len()
        ),
        Err(e) => e,
    };
    assert_eq!(e.location, at, "wrong location for: {e}");
    assert!(
        e.message.contains(needle),
        "message `{}` lacks `{needle}`",
        e.message
    );
    e
}

/// Every index in range, every position finite, one id per node.
#[track_caller]
fn check_invariants(m: &MeshFile) {
    let n = m.positions.len();
    assert_eq!(m.node_ids.len(), n);
    assert!(m.positions.iter().all(|p| p.is_finite()));
    assert!(m.tets.iter().flatten().all(|&i| (i as usize) < n));
    assert!(m.triangles.iter().flatten().all(|&i| (i as usize) < n));
}

fn cube_corner(i: usize) -> Vec3 {
    Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32)
}

// ---------------------------------------------------------------- sample files

#[test]
fn gmsh_22_mixed_elements_and_non_contiguous_ids() {
    let m = load("cube_mixed_v22.msh");
    check_invariants(&m);
    assert_eq!(m.node_ids, [40, 10, 81, 62, 21, 70, 32, 51]);
    assert_eq!(m.positions[2], Vec3::ONE);
    // 5 tets and a hexahedron split into 6 (both fill the cube).
    assert_eq!(m.tets.len(), 11);
    assert_eq!(m.triangles.len(), 2);
    assert_eq!(skipped(&m), [("line2", 3), ("point1", 1)]);
    // Element 106 is `10 21 32 51`: indices 1, 4, 6, 7.
    assert_eq!(m.tets[0], [1, 4, 6, 7]);
    let info = MeshInfo::of(&m);
    assert!(close(info.volume, 2.0), "{}", info.volume);
    assert_eq!(info.inverted, 0);
    assert_eq!(info.unused_nodes, 0);
    assert!(!info.closed, "two triangles are not a closed surface");
    assert_eq!(info.bounds, Some((Vec3::ZERO, Vec3::ONE)));
}

#[test]
fn gmsh_41_blocks_and_entities() {
    let m = load("cube_v41.msh");
    check_invariants(&m);
    assert_eq!(m.node_ids, [105, 106, 107, 108, 1, 2, 3, 4]);
    assert_eq!(m.positions[3], Vec3::ONE);
    assert_eq!((m.tets.len(), m.triangles.len()), (6, 12));
    assert_eq!(skipped(&m), [("line2", 2)]);
    let info = MeshInfo::of(&m);
    assert!(close(info.volume, 1.0));
    assert!(info.closed);
    assert!(close(info.surface_area, 6.0));
}

#[test]
fn gmsh_version_1() {
    let m = load("cube_v1.msh");
    check_invariants(&m);
    assert_eq!(m.tets.len(), 5);
    assert_eq!(skipped(&m), [("point1", 1)]);
    let info = MeshInfo::of(&m);
    assert!(close(info.volume, 1.0));
    assert!(info.closed, "the boundary of the tets is closed");
}

#[test]
fn tetgen_in_millimetres_from_any_of_its_files() {
    let mm = ImportOptions {
        scale: 1e-3,
        ..ImportOptions::default()
    };
    for ext in ["node", "ele", "face"] {
        let m = load_mesh(&sample(&format!("cube_mm.{ext}")), &mm).unwrap();
        check_invariants(&m);
        assert_eq!(
            (m.positions.len(), m.tets.len(), m.triangles.len()),
            (8, 6, 12)
        );
        assert_eq!(m.node_ids, [1, 2, 3, 4, 5, 6, 7, 8]);
        assert_eq!(m.positions[7], Vec3::splat(1e-3));
        let info = MeshInfo::of(&m);
        assert!(close(info.volume, 1e-9), "{}", info.volume);
        assert!(info.closed);
        assert_eq!(info.inverted, 0);
    }
    // The same from bytes, without the faces: the surface is the tets' boundary.
    let node = std::fs::read(sample("cube_mm.node")).unwrap();
    let ele = std::fs::read(sample("cube_mm.ele")).unwrap();
    let m = parse_tetgen(&node, Some(&ele), None, &mm).unwrap();
    assert!(m.triangles.is_empty());
    assert_eq!(m.surface().triangles.len(), 12);
    assert!(MeshInfo::of(&m).closed);
}

#[test]
fn tetgen_tet10_keeps_the_corners() {
    let m = load("tet10.node");
    check_invariants(&m);
    assert_eq!(m.tets, [[0, 1, 2, 3]]);
    assert!(m.skipped.is_empty());
    let info = MeshInfo::of(&m);
    assert_eq!(info.unused_nodes, 6);
    assert!(close(info.volume, 1.0 / 6.0));
}

#[test]
fn vtk_legacy_cells_and_attributes() {
    let m = load("cube_legacy.vtk");
    check_invariants(&m);
    assert_eq!(m.node_ids, (0..8).collect::<Vec<u64>>());
    for (i, p) in m.positions.iter().enumerate() {
        assert_eq!(*p, cube_corner(i));
    }
    // 5 tets and a hexahedron split into 6 positive ones (both fill the cube).
    assert_eq!(m.tets.len(), 11);
    assert_eq!(skipped(&m), [("line2", 1), ("point1", 1)]);
    let info = MeshInfo::of(&m);
    assert!(close(info.volume, 2.0));
    assert_eq!(info.inverted, 0);
}

#[test]
fn vtk_51_offsets_and_connectivity() {
    let m = load("cube_v51.vtk");
    check_invariants(&m);
    assert_eq!((m.tets.len(), m.triangles.len()), (6, 12));
    let info = MeshInfo::of(&m);
    assert!(close(info.volume, 1.0));
    assert!(info.closed);
}

#[test]
fn vtk_polydata_quads_are_fanned() {
    let m = load("cube_quads_polydata.vtk");
    check_invariants(&m);
    assert_eq!(m.triangles.len(), 12);
    assert_eq!(skipped(&m), [("point1", 2), ("polyline", 1)]);
    let info = MeshInfo::of(&m);
    assert!(info.closed);
    assert!(close(info.volume, 1.0));
}

/// A binary legacy VTK file of the 5-tet cube: `double` points, classic cells.
fn binary_vtk_classic() -> Vec<u8> {
    let five: [[i32; 4]; 5] = [
        [0, 1, 2, 4],
        [3, 2, 1, 7],
        [5, 1, 4, 7],
        [6, 4, 2, 7],
        [1, 2, 4, 7],
    ];
    let mut f =
        b"# vtk DataFile Version 3.0\ncube\nBINARY\nDATASET UNSTRUCTURED_GRID\nPOINTS 8 double\n"
            .to_vec();
    for i in 0..8 {
        for c in cube_corner(i).to_array() {
            f.extend(f64::from(c).to_be_bytes());
        }
    }
    f.extend(b"\nCELLS 6 27\n");
    for t in five {
        f.extend(4i32.to_be_bytes());
        t.iter().for_each(|v| f.extend(v.to_be_bytes()));
    }
    f.extend(1i32.to_be_bytes());
    f.extend(5i32.to_be_bytes());
    f.extend(b"\nCELL_TYPES 6\n");
    for t in [10i32, 10, 10, 10, 10, 1] {
        f.extend(t.to_be_bytes());
    }
    f.extend(b"\nPOINT_DATA 8\nSCALARS s float\nLOOKUP_TABLE default\n");
    f.extend([0u8; 32]);
    f
}

#[test]
fn vtk_binary_both_layouts() {
    let m = parse_vtk(&binary_vtk_classic(), &opts()).unwrap();
    check_invariants(&m);
    assert_eq!(m.tets.len(), 5);
    assert_eq!(skipped(&m), [("point1", 1)]);
    assert!(close(MeshInfo::of(&m).volume, 1.0));
    let ascii = load("cube_legacy.vtk");
    assert_eq!(m.positions, ascii.positions);
    assert_eq!(m.tets, ascii.tets[..5]);

    // VTK 5.1: float points, int64 offsets and connectivity, one tet.
    let mut f =
        b"# vtk DataFile Version 5.1\nt\nBINARY\nDATASET UNSTRUCTURED_GRID\nPOINTS 4 float\n"
            .to_vec();
    for p in [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z] {
        p.to_array().iter().for_each(|c| f.extend(c.to_be_bytes()));
    }
    f.extend(b"\nCELLS 2 4\nOFFSETS vtktypeint64\n");
    [0i64, 4].iter().for_each(|v| f.extend(v.to_be_bytes()));
    f.extend(b"\nCONNECTIVITY vtktypeint64\n");
    [0i64, 1, 2, 3]
        .iter()
        .for_each(|v| f.extend(v.to_be_bytes()));
    f.extend(b"\nCELL_TYPES 1\n");
    f.extend(10i32.to_be_bytes());
    f.push(b'\n');
    let m = parse_vtk(&f, &opts()).unwrap();
    assert_eq!(m.tets, [[0, 1, 2, 3]]);
    assert_eq!(m.positions[3], Vec3::Z);
}

#[test]
fn obj_octahedron_every_corner_form() {
    let m = load("octahedron.obj");
    check_invariants(&m);
    assert_eq!(m.node_ids, [1, 2, 3, 4, 5, 6]);
    assert_eq!(m.triangles.len(), 8);
    assert_eq!(m.triangles[2], [1, 3, 4], "f -5 -3 -2 is vertices 2 4 5");
    let info = MeshInfo::of(&m);
    assert!(info.closed);
    assert!(close(info.volume, 4.0 / 3.0), "{}", info.volume);
}

#[test]
fn obj_quads_are_fanned_and_lines_counted() {
    let m = load("cube_quads.obj");
    check_invariants(&m);
    assert_eq!(m.triangles.len(), 12);
    assert_eq!(m.triangles[0], [0, 2, 3]);
    assert_eq!(m.triangles[1], [0, 3, 1]);
    assert_eq!(skipped(&m), [("line", 1)]);
    let info = MeshInfo::of(&m);
    assert!(info.closed);
    assert!(close(info.volume, 1.0));
}

#[test]
fn an_open_surface_is_not_closed() {
    let m = load("open_box.obj");
    let info = MeshInfo::of(&m);
    assert_eq!(info.triangles, 10);
    assert!(!info.closed);
    // A closed surface with one triangle flipped is not consistently oriented.
    let mut m = load("octahedron.obj");
    m.triangles[0].swap(1, 2);
    assert!(!MeshInfo::of(&m).closed);
}

#[test]
fn stl_ascii_cube_is_welded_and_closed() {
    let m = load("cube_ascii.stl");
    check_invariants(&m);
    assert_eq!((m.positions.len(), m.triangles.len()), (8, 12));
    assert_eq!(m.node_ids, (0..8).collect::<Vec<u64>>());
    let info = MeshInfo::of(&m);
    assert!(info.closed);
    assert!(close(info.volume, 1.0));
}

/// The octahedron as binary STL, its header starting with `solid` as some
/// exporters write it.
fn binary_octahedron() -> Vec<u8> {
    let v = [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z];
    let faces = [
        [0, 2, 4],
        [2, 1, 4],
        [1, 3, 4],
        [3, 0, 4],
        [0, 5, 2],
        [2, 5, 1],
        [1, 5, 3],
        [3, 5, 0],
    ];
    let mut f = b"solid octahedron (but binary)".to_vec();
    f.resize(80, 0);
    f.extend(8u32.to_le_bytes());
    for t in faces {
        f.extend([0u8; 12]);
        for i in t {
            v[i].to_array()
                .iter()
                .for_each(|c| f.extend(c.to_le_bytes()));
        }
        f.extend([0u8; 2]);
    }
    f
}

#[test]
fn stl_binary_octahedron() {
    let bytes = binary_octahedron();
    assert_eq!(bytes.len(), 84 + 50 * 8);
    let m = parse_stl(&bytes, &opts()).unwrap();
    check_invariants(&m);
    assert_eq!((m.positions.len(), m.triangles.len()), (6, 8));
    let info = MeshInfo::of(&m);
    assert!(info.closed);
    assert_eq!(info.volume, 4.0 / 3.0);
    // -0 and +0 weld.
    let mut m2 = bytes.clone();
    m2[84 + 12 + 4..84 + 12 + 8].copy_from_slice(&(-0.0f32).to_le_bytes());
    assert_eq!(parse_stl(&m2, &opts()).unwrap().positions.len(), 6);
}

#[test]
fn stl_degenerate_facets_are_counted() {
    let s = b"solid d\nfacet normal 0 0 0\nouter loop\nvertex 0 0 0\nvertex 0 0 0\nvertex 1 0 0\nendloop\nendfacet\nendsolid d\n";
    let m = parse_stl(s, &opts()).unwrap();
    assert!(m.triangles.is_empty());
    assert_eq!(skipped(&m), [("degenerate_facet", 1)]);
}

#[test]
fn an_inverted_tet_is_counted() {
    let m = load("one_inverted.msh");
    let info = MeshInfo::of(&m);
    assert_eq!(info.inverted, 1);
    assert!(info.volume.abs() < 1e-12);
    let text = info.to_string();
    assert!(text.contains("1 inverted"), "{text}");
}

#[test]
fn mesh_info_display() {
    let text = MeshInfo::of(&load("cube_mixed_v22.msh")).to_string();
    for needle in [
        "nodes:      8",
        "tets:       11",
        "3 line2, 1 point1",
        "not closed",
    ] {
        assert!(text.contains(needle), "{text}");
    }
    let empty = MeshInfo::of(&MeshFile::default());
    assert_eq!(empty.bounds, None);
    assert!(!empty.closed);
}

// ---------------------------------------------------------------- round trips

/// A tet mesh with awkward coordinates (to exercise the digits written).
fn awkward_tets() -> TetMesh {
    let mut m = procedural::box_tets(
        Vec3::new(-0.0123, 1e-5, 12345.678),
        Vec3::new(0.0317, 3.3e-3, 0.1),
        [2, 3, 2],
    );
    for (i, p) in m.positions.iter_mut().enumerate() {
        *p += Vec3::splat(i as f32 * 1.234_567e-6);
    }
    m
}

#[track_caller]
fn same_tets(m: &MeshFile, t: &TetMesh) {
    check_invariants(m);
    assert_eq!(
        m.positions, t.positions,
        "positions must read back bit for bit"
    );
    assert_eq!(m.tets, t.tets);
}

#[test]
fn round_trip_each_writer() {
    let t = awkward_tets();
    let surface = t.boundary_triangles();
    let tri = TriMesh {
        positions: t.positions.clone(),
        triangles: surface.clone(),
    };

    let mut buf = Vec::new();
    write_vtk_unstructured(&mut buf, &t).unwrap();
    same_tets(&parse_vtk(&buf, &opts()).unwrap(), &t);

    buf.clear();
    write_gmsh22(&mut buf, &t, Some(&surface)).unwrap();
    let m = parse_gmsh(&buf, &opts()).unwrap();
    same_tets(&m, &t);
    assert_eq!(m.triangles, surface);

    buf.clear();
    write_obj(&mut buf, &tri).unwrap();
    let m = parse_obj(&buf, &opts()).unwrap();
    assert_eq!(m.positions, tri.positions);
    assert_eq!(m.triangles, surface);

    for binary in [false, true] {
        buf.clear();
        if binary {
            write_stl_binary(&mut buf, &tri).unwrap();
        } else {
            write_stl_ascii(&mut buf, &tri).unwrap();
        }
        let m = parse_stl(&buf, &opts()).unwrap();
        check_invariants(&m);
        assert_eq!(m.triangles.len(), surface.len());
        for (a, b) in m.triangles.iter().zip(&surface) {
            assert_eq!(
                a.map(|i| m.positions[i as usize]),
                b.map(|i| tri.positions[i as usize])
            );
        }
        let info = MeshInfo::of(&m);
        assert!(info.closed);
        assert!(close(info.volume, t.volume()));
    }

    let dir = std::env::temp_dir().join(format!("viscera-mesh-io-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    write_tetgen(&dir.join("box.1"), &t).unwrap();
    same_tets(&load_mesh(&dir.join("box.1.ele"), &opts()).unwrap(), &t);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn save_mesh_by_extension() {
    let t = awkward_tets();
    let surface = TriMesh {
        positions: t.positions.clone(),
        triangles: t.boundary_triangles(),
    };
    let dir = std::env::temp_dir().join(format!("viscera-save-mesh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for name in ["a.msh", "a.vtk", "a.node"] {
        let p = dir.join(name);
        save_mesh(&p, Some(&t), &surface).unwrap();
        let m = load_mesh(&p, &opts()).unwrap();
        same_tets(&m, &t);
        if name != "a.vtk" {
            assert_eq!(m.triangles, surface.triangles, "{name}");
        }
    }
    for name in ["s.obj", "s.stl", "s.vtk", "s.msh"] {
        let p = dir.join(name);
        save_mesh(&p, None, &surface).unwrap();
        let info = MeshInfo::of(&load_mesh(&p, &opts()).unwrap());
        assert!(info.closed, "{name}");
        assert!(close(info.volume, t.volume()), "{name}");
    }
    assert!(save_mesh(&dir.join("x.ply"), None, &surface).is_err());
    assert!(save_mesh(&dir.join("x.node"), None, &surface).is_err());
    std::fs::remove_dir_all(&dir).ok();
}

// ---------------------------------------------------------------- malformed input

const GMSH_HEAD: &str = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n";

fn gmsh(body: &str) -> Result<MeshFile, MeshError> {
    parse_gmsh(format!("{GMSH_HEAD}{body}").as_bytes(), &opts())
}

const TWO_NODES: &str = "$Nodes\n2\n1 0 0 0\n2 1 0 0\n$EndNodes\n";

#[test]
fn gmsh_errors() {
    // Lines: 1-3 $MeshFormat, 4 $Nodes, 5 count, 6.. nodes.
    fails_at(
        gmsh("$Nodes\n2\n1 0 0 0\n2 0 x 0\n$EndNodes\n"),
        Location::Line(7),
        "`x`",
    );
    fails_at(
        gmsh("$Nodes\n2\n1 0 0 0\n2 0 1e999 0\n$EndNodes\n"),
        Location::Line(7),
        "not finite",
    );
    fails_at(
        gmsh("$Nodes\n2\n1 0 0 0\n1 1 0 0\n$EndNodes\n"),
        Location::Line(7),
        "node 1 is defined twice",
    );
    let e = fails_at(
        gmsh(&format!(
            "{TWO_NODES}$Elements\n1\n17 2 0 1 2 99\n$EndElements\n"
        )),
        Location::Line(11),
        "element 17 refers to node 99, which the $Nodes section does not define",
    );
    assert_eq!(e.to_string(), format!("<input>:11: {}", e.message));
    fails_at(
        gmsh(&format!(
            "{TWO_NODES}$Elements\n1\n5 4 0 1 2 1\n$EndElements\n"
        )),
        Location::Line(11),
        "element 5 (tet4) has 3 nodes; tet4 has 4",
    );
    // Truncated: ends inside $Nodes (line 6 is the last line).
    fails_at(gmsh("$Nodes\n3\n1 0 0 0"), Location::Line(6), "truncated");
    fails_at(
        gmsh(&format!("{TWO_NODES}$Elements\n1\n")),
        Location::Line(10),
        "truncated",
    );
    // Counts that disagree with the data.
    fails_at(
        gmsh("$Nodes\n3\n1 0 0 0\n2 1 0 0\n$EndNodes\n"),
        Location::Line(8),
        "ends early, after 2 of the 3 nodes",
    );
    fails_at(
        gmsh("$Nodes\n1\n1 0 0 0\n2 1 0 0\n$EndNodes\n"),
        Location::Line(7),
        "more than the 1 nodes",
    );
    // Wrong header, binary, unsupported version, no nodes.
    fails_at(
        parse_gmsh(b"\n# not gmsh\nv 0 0 0\n", &opts()),
        Location::Line(2),
        "section header",
    );
    fails_at(
        parse_gmsh(b"$MeshFormat\n2.2 1 8\n", &opts()),
        Location::Line(2),
        "binary .msh is not supported; re-save as ASCII",
    );
    fails_at(
        parse_gmsh(b"$MeshFormat\n4 0 8\n$EndMeshFormat\n", &opts()),
        Location::Line(2),
        "4.0",
    );
    fails_at(gmsh(""), Location::File, "no $Nodes");
    fails_at(parse_gmsh(b"", &opts()), Location::File, "empty");
    fails_at(
        gmsh("$Comments\nhello\n"),
        Location::Line(5),
        "no $EndComments",
    );
    // Version 4.1: block totals against the header.
    let v4 = "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 3 1 3\n3 1 0 2\n1\n2\n0 0 0\n1 0 0\n$EndNodes\n";
    fails_at(
        parse_gmsh(v4.as_bytes(), &opts()),
        Location::Line(5),
        "gives 3 nodes, but its blocks hold 2",
    );
}

#[test]
fn tetgen_errors() {
    let node = b"# cube\n3 3 0 0\n1 0 0 0\n2 1 0 0\n3 0 1 0\n";
    let o = opts();
    fails_at(
        parse_tetgen(b"2 3 0 0\n1 0 0 0\n2 1 zero 0\n", None, None, &o),
        Location::Line(3),
        "in the .node file: expected the y coordinate",
    );
    fails_at(
        parse_tetgen(b"1 3 0 0\n1 0 0 nan\n", None, None, &o),
        Location::Line(2),
        "not finite",
    );
    fails_at(
        parse_tetgen(b"1 2 0 0\n1 0 0\n", None, None, &o),
        Location::Line(1),
        "dimension is 2",
    );
    fails_at(
        parse_tetgen(b"1 3 0 1\n1 0 0 0\n", None, None, &o),
        Location::Line(2),
        "a node line has 4 values; the header says 5",
    );
    fails_at(
        parse_tetgen(b"1 3 0 0\n1 0 0 0\n2 1 1 1\n", None, None, &o),
        Location::Line(3),
        "more than the 1 nodes",
    );
    fails_at(
        parse_tetgen(b"3 3 0 0\n1 0 0 0\n", None, None, &o),
        Location::Line(2),
        "truncated",
    );
    fails_at(
        parse_tetgen(b"", None, None, &o),
        Location::File,
        ".node file is empty",
    );
    fails_at(
        parse_tetgen(node, Some(b"1 4 0\n# tets\n1 1 2 3 9\n"), None, &o),
        Location::Line(3),
        "in the .ele file: tet 1 refers to node 9, which the .node file does not define",
    );
    fails_at(
        parse_tetgen(node, Some(b"2 4 0\n1 1 2 3 1\n"), None, &o),
        Location::Line(2),
        "in the .ele file: the file is truncated",
    );
    fails_at(
        parse_tetgen(node, Some(b"1 8 0\n"), None, &o),
        Location::Line(1),
        "8 nodes per tet",
    );
    fails_at(
        parse_tetgen(node, None, Some(b"1 1\n1 1 2 4 0\n"), &o),
        Location::Line(2),
        "in the .face file: face 1 refers to node 4",
    );
}

#[test]
fn tetgen_load_names_the_file_at_fault() {
    let dir = std::env::temp_dir().join(format!("viscera-tetgen-err-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("m.node"),
        "4 3 0 0\n0 0 0 0\n1 1 0 0\n2 0 1 0\n3 0 0 1\n",
    )
    .unwrap();
    std::fs::write(dir.join("m.ele"), "1 4 0\n0 0 1 2 x\n").unwrap();
    let e = load_mesh(&dir.join("m.node"), &opts()).unwrap_err();
    assert_eq!(e.path.as_deref(), Some(dir.join("m.ele").as_path()));
    assert_eq!(e.location, Location::Line(2));
    assert!(
        e.to_string()
            .starts_with(&format!("{}:2: ", dir.join("m.ele").display())),
        "{e}"
    );
    std::fs::remove_file(dir.join("m.node")).unwrap();
    let e = load_mesh(&dir.join("m.ele"), &opts()).unwrap_err();
    assert_eq!(e.path.as_deref(), Some(dir.join("m.node").as_path()));
    assert_eq!(e.location, Location::File);
    std::fs::remove_dir_all(&dir).ok();
}

const VTK_HEAD: &str = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\n";

fn vtk(body: &str) -> Result<MeshFile, MeshError> {
    parse_vtk(format!("{VTK_HEAD}{body}").as_bytes(), &opts())
}

const VTK_POINTS: &str = "POINTS 4 float\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n";

#[test]
fn vtk_errors() {
    // Lines: 1-4 header, 5 POINTS, 6-9 points, 10 CELLS, 11 cells, 12 CELL_TYPES, 13.
    fails_at(
        parse_vtk(b"# vtk output\nt\nASCII\n", &opts()),
        Location::Line(1),
        "not a VTK legacy file",
    );
    fails_at(
        parse_vtk(b"# vtk DataFile Version 3.0\nt\nUTF8\n", &opts()),
        Location::Line(3),
        "`ASCII` or `BINARY`",
    );
    fails_at(
        vtk("POINTS 2 float\n0 0 0\n1 0 O\n"),
        Location::Line(7),
        "`O`",
    );
    fails_at(
        vtk("POINTS 2 float\n0 0 0\n1 0 inf\n"),
        Location::Line(7),
        "not finite",
    );
    fails_at(
        vtk("POINTS 3 float\n0 0 0\n1 0 0\n"),
        Location::Line(7),
        "truncated",
    );
    fails_at(
        vtk(&format!(
            "{VTK_POINTS}CELLS 1 5\n4 0 1 2 4\nCELL_TYPES 1\n10\n"
        )),
        Location::Line(11),
        "cell 0 refers to point 4, but POINTS holds 4 points",
    );
    fails_at(
        vtk(&format!(
            "{VTK_POINTS}CELLS 1 5\n4 0 1 2 3\nCELL_TYPES 2\n10\n10\n"
        )),
        Location::Line(12),
        "CELL_TYPES gives 2 types for the 1 cells",
    );
    fails_at(
        vtk(&format!(
            "{VTK_POINTS}CELLS 2 5\n4 0 1 2 3\nCELL_TYPES 1\n10\n"
        )),
        Location::Line(10),
        "CELLS gives 2 cells in 5 values",
    );
    fails_at(
        vtk(&format!(
            "{VTK_POINTS}CELLS 1 4\n3 0 1 2\nCELL_TYPES 1\n10\n"
        )),
        Location::Line(13),
        "cell 0 is a tetra (type 10) but has 3 points",
    );
    fails_at(
        vtk(&format!("{VTK_POINTS}CELLS 1 5\n4 0 1 2 3\n")),
        Location::Line(10),
        "CELLS without a CELL_TYPES",
    );
    fails_at(
        vtk("POINTS 1 float\n0 0 0 1\n"),
        Location::Line(6),
        "does the count before it match its data?",
    );
    fails_at(
        parse_vtk(
            b"# vtk DataFile Version 3.0\nt\nASCII\nDATASET STRUCTURED_POINTS\n",
            &opts(),
        ),
        Location::Line(4),
        "STRUCTURED_POINTS is not supported",
    );
    fails_at(vtk(""), Location::File, "no POINTS");

    // Binary: located by byte.
    let good = binary_vtk_classic();
    let points_at = good.windows(6).position(|w| w == b"float\n").unwrap();
    let _ = points_at;
    let data_start =
        b"# vtk DataFile Version 3.0\ncube\nBINARY\nDATASET UNSTRUCTURED_GRID\nPOINTS 8 double\n"
            .len();
    let cut = &good[..data_start + 100];
    fails_at(
        parse_vtk(cut, &opts()),
        Location::Byte(cut.len() as u64),
        "truncated",
    );
    let mut bad = good.clone();
    bad[data_start + 8 * 4..data_start + 8 * 5].copy_from_slice(&f64::NAN.to_be_bytes());
    fails_at(
        parse_vtk(&bad, &opts()),
        Location::Byte((data_start + 32) as u64),
        "not finite",
    );
}

#[test]
fn obj_errors() {
    let o = opts();
    fails_at(
        parse_obj(b"v 0 0 0\nv 1 0 0\nvx 1 1 1\n", &o),
        Location::Line(3),
        "unknown OBJ statement `vx`",
    );
    fails_at(
        parse_obj(b"v 0 0 0\nv 1 0 zero\n", &o),
        Location::Line(2),
        "`zero`",
    );
    fails_at(
        parse_obj(b"# c\nv 0 0 0\nv 1 0 -inf\n", &o),
        Location::Line(3),
        "not finite",
    );
    fails_at(
        parse_obj(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", &o),
        Location::Line(4),
        "refers to vertex 4, but the file has 3 vertices",
    );
    fails_at(
        parse_obj(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n", &o),
        Location::Line(4),
        "refers to vertex -4",
    );
    fails_at(
        parse_obj(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", &o),
        Location::Line(4),
        "vertex 0 (OBJ counts vertices from 1)",
    );
    fails_at(
        parse_obj(b"v 0 0 0\nv 1 0 0\nf 1 2\n", &o),
        Location::Line(3),
        "a face has 2 corners",
    );
    fails_at(
        parse_obj(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/2/3/4 2 3\n", &o),
        Location::Line(4),
        "face corner",
    );
    fails_at(
        parse_obj(b"v 0 0\n", &o),
        Location::Line(1),
        "the z coordinate",
    );
    // Forward references are fine.
    let m = parse_obj(b"f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n", &o).unwrap();
    assert_eq!(m.triangles, [[0, 1, 2]]);
}

#[test]
fn stl_errors() {
    let o = opts();
    let facet = "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n";
    fails_at(
        parse_stl(format!("solid t\n{facet}").as_bytes(), &o),
        Location::Line(8),
        "truncated",
    );
    fails_at(
        parse_stl(
            b"solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 x 0\n",
            &o,
        ),
        Location::Line(5),
        "`x`",
    );
    fails_at(
        parse_stl(
            b"solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 1e40 0\n",
            &o,
        ),
        Location::Line(5),
        "not finite",
    );
    fails_at(
        parse_stl(b"solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nvertex 1 1 0\nendloop\n", &o),
        Location::Line(7),
        "more than three vertices",
    );
    fails_at(
        parse_stl(format!("solid t\n{facet}endsolid t\nfacet").as_bytes(), &o),
        Location::Line(10),
        "after `endsolid`",
    );
    fails_at(parse_stl(b"hello", &o), Location::File, "not an STL file");
    fails_at(parse_stl(b"", &o), Location::File, "empty");
    // Binary: a size that disagrees with the count.
    let good = binary_octahedron();
    let mut bin = good.clone();
    bin[0] = b'x'; // no longer starts with `solid`
    fails_at(
        parse_stl(&bin[..bin.len() - 7], &o),
        Location::Byte((bin.len() - 7) as u64),
        "truncated",
    );
    let mut long = bin.clone();
    long.extend([0u8; 3]);
    fails_at(
        parse_stl(&long, &o),
        Location::Byte(bin.len() as u64),
        "3 more",
    );
    let mut nan = good;
    let at = 84 + 50 * 2 + 12 + 12 + 8;
    nan[at..at + 4].copy_from_slice(&f32::INFINITY.to_le_bytes());
    fails_at(parse_stl(&nan, &o), Location::Byte(at as u64), "not finite");
}

#[test]
fn huge_counts_do_not_allocate_before_the_data() {
    let o = opts();
    fails_at(
        gmsh("$Nodes\n18446744073709551615\n1 0 0 0\n"),
        Location::Line(6),
        "truncated",
    );
    fails_at(
        parse_gmsh(b"$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 4000000000000 1 2\n3 1 0 4000000000000\n1\n", &o),
        Location::Line(7),
        "truncated",
    );
    fails_at(
        parse_tetgen(b"99999999999999999 3 0 0\n1 0 0 0\n", None, None, &o),
        Location::Line(2),
        "truncated",
    );
    fails_at(
        vtk("POINTS 4000000000000000 float\n0 0 0\n"),
        Location::Line(6),
        "truncated",
    );
    fails_at(
        vtk(&format!(
            "{VTK_POINTS}CELLS 4000000000000 4000000000000000\n4 0 1 2 3\n"
        )),
        Location::Line(11),
        "truncated",
    );
    let bin = b"# vtk DataFile Version 3.0\nt\nBINARY\nDATASET POLYDATA\nPOINTS 4000000000000000 float\n\0\0\0\0";
    fails_at(
        parse_vtk(bin, &o),
        Location::Byte(bin.len() as u64),
        "truncated",
    );
    let mut stl = vec![0u8; 80];
    stl.extend(u32::MAX.to_le_bytes());
    fails_at(parse_stl(&stl, &o), Location::Byte(84), "truncated");
}

#[test]
fn dispatch_and_paths() {
    let bytes = std::fs::read(sample("cube_v41.msh")).unwrap();
    assert_eq!(
        parse_mesh(&bytes, MeshFormat::Gmsh, &opts()).unwrap(),
        load("cube_v41.msh")
    );
    let e = load_mesh(Path::new("mesh.ply"), &opts()).unwrap_err();
    assert_eq!(e.location, Location::File);
    let e = load_mesh(&sample("missing.obj"), &opts()).unwrap_err();
    assert!(e.message.contains("cannot read"), "{e}");
    assert_eq!(
        MeshFormat::from_path(Path::new("A.STL")),
        Some(MeshFormat::Stl)
    );
    let bad = ImportOptions {
        scale: 0.0,
        ..ImportOptions::default()
    };
    fails_at(parse_obj(b"v 0 0 0\n", &bad), Location::File, "scale");
    // An error from a file names it.
    let e = load_mesh(
        &sample("cube_v41.msh"),
        &ImportOptions {
            scale: f32::NAN,
            ..ImportOptions::default()
        },
    )
    .unwrap_err();
    assert_eq!(e.path.as_deref(), Some(sample("cube_v41.msh").as_path()));
}

#[test]
fn crlf_line_endings_read_the_same() {
    for (name, format) in [
        ("cube_v41.msh", MeshFormat::Gmsh),
        ("cube_v51.vtk", MeshFormat::VtkLegacy),
        ("octahedron.obj", MeshFormat::Obj),
        ("cube_ascii.stl", MeshFormat::Stl),
        ("cube_mm.node", MeshFormat::TetGen),
    ] {
        let text = std::fs::read_to_string(sample(name)).unwrap();
        let crlf = text.replace('\n', "\r\n");
        let a = parse_mesh(text.as_bytes(), format, &opts()).unwrap();
        let b = parse_mesh(crlf.as_bytes(), format, &opts()).unwrap();
        assert_eq!(a, b, "{name}");
    }
    // Lines are still counted right.
    let bad = "$MeshFormat\r\n2.2 0 8\r\n$EndMeshFormat\r\n$Nodes\r\n1\r\n1 0 0 q\r\n$EndNodes\r\n";
    fails_at(
        parse_gmsh(bad.as_bytes(), &opts()),
        Location::Line(6),
        "`q`",
    );
}

#[test]
fn a_cut_binary_stl_starting_with_solid_says_so() {
    let bytes = binary_octahedron();
    let e = fails_at(
        parse_stl(&bytes[..bytes.len() - 1], &opts()),
        Location::Line(1),
        "",
    );
    assert!(
        e.message
            .contains("its 8 triangles need 484 bytes, and it has 483"),
        "{e}"
    );
}
