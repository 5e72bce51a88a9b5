//! VTK XML meshes (`.vtu`, `.vtp`): files written by meshio (an independent
//! implementation; `tests/data/vtk_xml/make_fixtures.py`) read with the exact counts,
//! positions and volumes; viscera's own writer read back exactly in every encoding;
//! malformed files refused with an error naming the place.

use glam::Vec3;
use viscera::geometry::measure::tets_volume;
use viscera::geometry::{TetMesh, TriMesh};
use viscera::io::{
    load_mesh, parse_vtp, parse_vtu, write_vtp, write_vtu, ImportOptions, Location, MeshFile,
    MeshInfo, VtkXmlEncoding,
};

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data/vtk_xml/");
const FORMS: [&str; 3] = ["ascii", "binary", "zlib"];

fn read(name: &str) -> MeshFile {
    let path = std::path::PathBuf::from(DATA).join(name);
    load_mesh(&path, &ImportOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

fn assert_all_positive(m: &MeshFile) {
    for t in &m.tets {
        assert!(
            tets_volume(&m.positions, &[*t]) > 0.0,
            "tet {t:?} not positive"
        );
    }
}

#[test]
fn hex_cube_splits_into_48_positive_tets_of_volume_1() {
    for form in FORMS {
        let m = read(&format!("hex_cube_{form}.vtu"));
        assert_eq!(m.positions.len(), 27, "{form}");
        assert_eq!(m.tets.len(), 48, "{form}");
        assert!(m.triangles.is_empty() && m.skipped.is_empty(), "{form}");
        assert_all_positive(&m);
        assert!(
            (tets_volume(&m.positions, &m.tets) - 1.0).abs() < 1e-9,
            "{form}"
        );
        // Point 13 is the centre (i = j = k = 1 in steps of 1/2).
        assert_eq!(m.positions[13], Vec3::splat(0.5), "{form}");
        // Conforming: the boundary of the split is the cube's 6 faces as 2 triangles
        // each per hex face, 48 in all (a non-conforming split would leave inner faces).
        assert_eq!(m.surface().triangles.len(), 48, "{form}");
        let info = MeshInfo::of(&m);
        assert_eq!(info.inverted, 0);
    }
}

#[test]
fn appended_raw_in_two_pieces_reads_like_the_inline_forms() {
    let m = read("hex_cube_appended_2pieces.vtu");
    // Two pieces of 4 hexes, 18 points each (the 9 middle points are in both).
    assert_eq!(m.positions.len(), 36);
    assert_eq!(m.tets.len(), 48);
    assert_all_positive(&m);
    assert!((tets_volume(&m.positions, &m.tets) - 1.0).abs() < 1e-9);
    // The second piece's cells index its own points, offset by the first piece's 18.
    assert!(m.tets[24..].iter().flatten().all(|&i| i >= 18));
    assert!(m.tets[..24].iter().flatten().all(|&i| i < 18));
}

#[test]
fn tets_read_as_written() {
    for form in FORMS {
        let m = read(&format!("tets_{form}.vtu"));
        assert_eq!((m.positions.len(), m.tets.len()), (8, 5), "{form}");
        assert_eq!(m.positions[6], Vec3::ONE);
        assert_eq!(m.tets[0], [0, 1, 3, 4]);
        assert_all_positive(&m);
        assert!((tets_volume(&m.positions, &m.tets) - 1.0).abs() < 1e-9);
    }
}

#[test]
fn mixed_hex_wedge_tet_grid_has_volume_five_thirds() {
    for form in FORMS {
        let m = read(&format!("mixed_{form}.vtu"));
        assert_eq!(m.positions.len(), 11, "{form}");
        assert_eq!(m.tets.len(), 6 + 3 + 1, "{form}");
        assert_all_positive(&m);
        let v = tets_volume(&m.positions, &m.tets);
        assert!((v - 5.0 / 3.0).abs() < 1e-9, "{form}: {v}");
        // The hex and the wedge share the face x = 1: it must be cut the same way
        // from both sides, so the boundary is closed.
        let info = MeshInfo::of(&m);
        assert!(info.closed, "{form}: {info}");
    }
}

#[test]
fn octahedron_surfaces_vtu_and_vtp() {
    for (name, sign) in [("octahedron", 1.0), ("octahedron_inside_out", -1.0)] {
        let mut files: Vec<String> = FORMS.iter().map(|f| format!("{name}_{f}.vtu")).collect();
        files.push(format!("{name}_binary.vtp"));
        if sign > 0.0 {
            files.push("octahedron_ascii.vtp".into());
            files.push("octahedron_zlib.vtp".into());
        }
        for file in files {
            let m = read(&file);
            assert_eq!((m.positions.len(), m.triangles.len()), (6, 8), "{file}");
            assert_eq!(m.positions[0], Vec3::X, "{file}");
            let info = MeshInfo::of(&m);
            assert!(info.closed, "{file}");
            assert!(
                (info.volume - sign * 4.0 / 3.0).abs() < 1e-6,
                "{file}: {}",
                info.volume
            );
        }
    }
}

fn cube_tets() -> TetMesh {
    let m = read("mixed_binary.vtu");
    TetMesh {
        positions: m
            .positions
            .iter()
            .map(|p| *p * 0.1 + Vec3::new(1e-3, -2.5e-7, 1.0 / 3.0))
            .collect(),
        tets: m.tets,
    }
}

const ENCODINGS: [VtkXmlEncoding; 5] = [
    VtkXmlEncoding::Ascii,
    VtkXmlEncoding::Binary,
    VtkXmlEncoding::BinaryZlib,
    VtkXmlEncoding::Appended,
    VtkXmlEncoding::AppendedZlib,
];

#[test]
fn writer_output_reads_back_exactly_in_every_encoding() {
    let tets = cube_tets();
    let surface = TriMesh {
        positions: tets.positions.clone(),
        triangles: tets.boundary_triangles(),
    };
    for enc in ENCODINGS {
        let mut buf = Vec::new();
        write_vtu(&mut buf, &tets, enc).unwrap();
        let m =
            parse_vtu(&buf, &ImportOptions::default()).unwrap_or_else(|e| panic!("{enc:?}: {e}"));
        assert_eq!(m.positions, tets.positions, "{enc:?}");
        assert_eq!(m.tets, tets.tets, "{enc:?}");
        let mut buf = Vec::new();
        write_vtp(&mut buf, &surface, enc).unwrap();
        let m =
            parse_vtp(&buf, &ImportOptions::default()).unwrap_or_else(|e| panic!("{enc:?}: {e}"));
        assert_eq!(m.positions, surface.positions, "{enc:?}");
        assert_eq!(m.triangles, surface.triangles, "{enc:?}");
    }
}

/// Writes viscera's files for `check_meshio_reads.py` into `$VISCERA_VTK_XML_OUT`
/// (`cargo test -p viscera-tests --test vtk_xml -- --ignored`).
#[test]
#[ignore = "writes files for tests/data/vtk_xml/check_meshio_reads.py"]
fn write_files_for_meshio() {
    let dir = std::env::var("VISCERA_VTK_XML_OUT").expect("set VISCERA_VTK_XML_OUT");
    let dir = std::path::PathBuf::from(dir);
    std::fs::create_dir_all(&dir).unwrap();
    let tets = cube_tets();
    let surface = TriMesh {
        positions: tets.positions.clone(),
        triangles: tets.boundary_triangles(),
    };
    for enc in ENCODINGS {
        let name = format!("{enc:?}").to_lowercase();
        let mut f = std::fs::File::create(dir.join(format!("tets_{name}.vtu"))).unwrap();
        write_vtu(&mut f, &tets, enc).unwrap();
        let mut f = std::fs::File::create(dir.join(format!("surface_{name}.vtp"))).unwrap();
        write_vtp(&mut f, &surface, enc).unwrap();
    }
}

fn vtu_err(text: &str) -> viscera::io::MeshError {
    parse_vtu(text.as_bytes(), &ImportOptions::default()).expect_err("must be refused")
}

fn grid(points: &str, conn: &str, offsets: &str, types: &str, n: usize) -> String {
    format!(
        "<VTKFile type=\"UnstructuredGrid\">\n<UnstructuredGrid>\n\
         <Piece NumberOfPoints=\"4\" NumberOfCells=\"{n}\">\n<Points>\n{points}\n</Points>\n\
         <Cells>\n{conn}\n{offsets}\n{types}\n</Cells>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n"
    )
}

const PTS: &str = "<DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"ascii\">\
                   0 0 0 1 0 0 0 1 0 0 0 1</DataArray>";
const CONN: &str =
    "<DataArray type=\"Int32\" Name=\"connectivity\" format=\"ascii\">0 1 2 3</DataArray>";
const OFFS: &str = "<DataArray type=\"Int32\" Name=\"offsets\" format=\"ascii\">4</DataArray>";
const TYPES: &str = "<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">10</DataArray>";

#[test]
fn a_minimal_ascii_grid_reads() {
    let m = parse_vtu(
        grid(PTS, CONN, OFFS, TYPES, 1).as_bytes(),
        &ImportOptions::default(),
    )
    .unwrap();
    assert_eq!(m.tets, vec![[0, 1, 2, 3]]);
}

#[test]
fn errors_name_the_place() {
    // Index past the points.
    let e = vtu_err(&grid(
        PTS,
        &CONN.replace("0 1 2 3", "0 1 2 12"),
        OFFS,
        TYPES,
        1,
    ));
    assert_eq!(e.location, Location::Line(8));
    assert!(
        e.message.contains(
            "<DataArray Name=\"connectivity\">: value 12 at index 3 is past the 4 points"
        ),
        "{e}"
    );
    // Unknown data type.
    let e = vtu_err(&grid(
        &PTS.replace("Float32", "Float16"),
        CONN,
        OFFS,
        TYPES,
        1,
    ));
    assert_eq!(e.location, Location::Line(5));
    assert!(e.message.contains("type=`Float16`"), "{e}");
    // Wrong number of components.
    let e = vtu_err(&grid(&PTS.replace("\"3\"", "\"2\""), CONN, OFFS, TYPES, 1));
    assert!(
        e.message.contains("NumberOfComponents=2, points need 3"),
        "{e}"
    );
    // Offsets out of order / past the connectivity.
    let e = vtu_err(&grid(PTS, CONN, &OFFS.replace(">4<", ">9<"), TYPES, 1));
    assert!(e.message.contains("connectivity"), "{e}");
    let e = vtu_err(&grid(
        PTS,
        CONN,
        &OFFS.replace(">4<", ">4 2<"),
        &TYPES.replace(">10<", ">10 10<"),
        2,
    ));
    assert!(e.message.contains("offset 2 at index 1 is below"), "{e}");
    // A tet with the wrong point count.
    let e = vtu_err(&grid(PTS, CONN, &OFFS.replace(">4<", ">3<"), TYPES, 1));
    assert!(e.message.contains("connectivity"), "{e}");
    // Not a number.
    let e = vtu_err(&grid(
        &PTS.replace("0 0 1<", "0 0 x<"),
        CONN,
        OFFS,
        TYPES,
        1,
    ));
    assert!(e.message.contains("value 11 is `x`"), "{e}");
    // Wrong root type, malformed XML, empty input.
    assert!(parse_vtp(
        grid(PTS, CONN, OFFS, TYPES, 1).as_bytes(),
        &ImportOptions::default()
    )
    .unwrap_err()
    .message
    .contains("expected \"PolyData\""));
    let e = vtu_err("<VTKFile type=\"UnstructuredGrid\"><UnstructuredGrid></Wrong>");
    assert!(e.message.contains("malformed XML"), "{e}");
    assert_eq!(vtu_err("").location, Location::File);
}

/// A copy of a fixture with `from` replaced by `to` (once).
fn edited(name: &str, from: &str, to: &str) -> Vec<u8> {
    let bytes = std::fs::read(format!("{DATA}{name}")).unwrap();
    let at = bytes
        .windows(from.len())
        .position(|w| w == from.as_bytes())
        .unwrap_or_else(|| panic!("{from} not in {name}"));
    [&bytes[..at], to.as_bytes(), &bytes[at + from.len()..]].concat()
}

#[test]
fn binary_and_compressed_errors() {
    let opts = ImportOptions::default();
    // Truncated base64 (cut inside the points' data).
    let text = std::fs::read_to_string(format!("{DATA}tets_binary.vtu")).unwrap();
    let start = text.find("format=\"binary\">").unwrap() + "format=\"binary\">".len();
    let mut cut = text.clone();
    cut.replace_range(start + 10..start + 40, "");
    let e = parse_vtu(cut.as_bytes(), &opts).unwrap_err();
    assert!(matches!(e.location, Location::Line(_)), "{e}");
    assert!(e.message.contains("Name=\"Points\""), "{e}");
    // Bad base64 characters.
    let mut bad = text.clone();
    bad.replace_range(start + 8..start + 9, "*");
    let e = parse_vtu(bad.as_bytes(), &opts).unwrap_err();
    assert!(e.message.contains("bad base64"), "{e}");
    // Mismatched compressed sizes: the points' header claims another block size.
    let z = std::fs::read_to_string(format!("{DATA}tets_zlib.vtu")).unwrap();
    let s = z.find("format=\"binary\">\n").unwrap() + "format=\"binary\">\n".len();
    let head_end = s + z[s..].find('=').unwrap() + 2;
    let head = base64::decode_header(&z[s..head_end]);
    let mut h = head.clone();
    h[8] = h[8].wrapping_add(4); // last_blocksize
    let mut z2 = z.clone();
    z2.replace_range(s..head_end, &base64::encode(&h));
    let e = parse_vtu(z2.as_bytes(), &opts).unwrap_err();
    assert!(e.message.contains("inflates to"), "{e}");
    let mut h = head;
    h[12] = h[12].wrapping_add(100); // compressed size
    let mut z3 = z;
    z3.replace_range(s..head_end, &base64::encode(&h));
    let e = parse_vtu(z3.as_bytes(), &opts).unwrap_err();
    assert!(e.message.contains("compressed block 0"), "{e}");
    // Appended: offset past the data, no appended block.
    let e = parse_vtu(
        &edited(
            "hex_cube_appended_2pieces.vtu",
            "offset=\"0\"",
            "offset=\"99999\"",
        ),
        &opts,
    )
    .unwrap_err();
    assert!(
        e.message.contains("offset=\"99999\" is past the end"),
        "{e}"
    );
    let e = parse_vtu(
        &edited("hex_cube_appended_2pieces.vtu", "<AppendedData", "<Other"),
        &opts,
    )
    .unwrap_err();
    assert!(
        e.message.contains("malformed XML") || e.message.contains("no <AppendedData>"),
        "{e}"
    );
    // An unknown cell type is skipped and counted.
    let m = parse_vtu(
        grid(PTS, CONN, OFFS, &TYPES.replace(">10<", ">71<"), 1).as_bytes(),
        &opts,
    )
    .unwrap();
    assert_eq!(m.skipped, vec![("vtk_type71".to_owned(), 1)]);
    // Every prefix of every fixture: an error or a mesh, never a panic.
    for name in [
        "tets_zlib.vtu",
        "hex_cube_appended_2pieces.vtu",
        "octahedron_binary.vtp",
    ] {
        let bytes = std::fs::read(format!("{DATA}{name}")).unwrap();
        for n in (0..bytes.len()).step_by(7) {
            let _ = parse_vtu(&bytes[..n], &opts);
            let _ = parse_vtp(&bytes[..n], &opts);
        }
    }
}

/// A tiny base64 codec for editing fixtures (the test crate has no base64
/// dependency).
mod base64 {
    const A: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

    pub fn decode_header(s: &str) -> Vec<u8> {
        let mut bits = 0u32;
        let mut n = 0;
        let mut out = Vec::new();
        for c in s.bytes().take_while(|&c| c != b'=') {
            let v = A.iter().position(|&a| a == c).unwrap() as u32;
            bits = (bits << 6) | v;
            n += 6;
            if n >= 8 {
                n -= 8;
                out.push((bits >> n) as u8);
            }
        }
        out
    }

    pub fn encode(b: &[u8]) -> String {
        let mut out = String::new();
        for c in b.chunks(3) {
            let v = (u32::from(c[0]) << 16)
                | (u32::from(*c.get(1).unwrap_or(&0)) << 8)
                | u32::from(*c.get(2).unwrap_or(&0));
            for k in 0..4 {
                if k <= c.len() {
                    out.push(A[(v >> (18 - 6 * k) & 63) as usize] as char);
                } else {
                    out.push('=');
                }
            }
        }
        out
    }
}

#[test]
fn inside_out_surfaces_are_reported_and_flipped_on_request() {
    let path = std::path::PathBuf::from(DATA).join("octahedron_inside_out_binary.vtp");
    let m = load_mesh(&path, &ImportOptions::default()).unwrap();
    let info = MeshInfo::of(&m);
    assert!(info.closed && info.inside_out, "{info}");
    assert!(info.to_string().contains("INSIDE OUT"), "{info}");
    let flip = ImportOptions {
        flip_inside_out: true,
        ..ImportOptions::default()
    };
    let f = load_mesh(&path, &flip).unwrap();
    let info = MeshInfo::of(&f);
    assert!(info.closed && !info.inside_out, "{info}");
    assert!((info.volume - 4.0 / 3.0).abs() < 1e-6);
    for (a, b) in m.triangles.iter().zip(&f.triangles) {
        assert_eq!([a[0], a[2], a[1]], *b);
    }
    // A surface wound outward is left alone, and so are positive tets.
    let right = load_mesh(
        &std::path::PathBuf::from(DATA).join("octahedron_binary.vtp"),
        &flip,
    )
    .unwrap();
    assert_eq!(right, read("octahedron_binary.vtp"));
    assert!(!MeshInfo::of(&right).inside_out);
    let tets = load_mesh(
        &std::path::PathBuf::from(DATA).join("tets_ascii.vtu"),
        &flip,
    )
    .unwrap();
    assert_eq!(tets, read("tets_ascii.vtu"));
    // A negative tet has two corners swapped.
    let swapped = grid(PTS, &CONN.replace("0 1 2 3", "0 2 1 3"), OFFS, TYPES, 1);
    let m = parse_vtu(swapped.as_bytes(), &flip).unwrap();
    assert_eq!(m.tets, vec![[0, 1, 2, 3]]);
    assert_eq!(MeshInfo::of(&m).inverted, 0);
}

#[test]
fn big_endian_uint64_headers_and_base64_appended_data() {
    // Float32 points, Int32 connectivity, UInt16 offsets, Int8 types, big-endian.
    let m = read("tets_big_endian_base64_appended.vtu");
    assert_eq!(m, read("tets_ascii.vtu"));
}
