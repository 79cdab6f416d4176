//! The command-line front end: subcommands, the course's render flags, and
//! the mapping of every outcome to an exit code: 0 success, 2 the user's
//! error (a bad scene, flag or input file), 1 any other failure (an output
//! that could not be written, an internal error).

pub mod args;
pub mod bench;
pub mod contact_sheet;
pub mod converge;
pub mod convert;
pub mod flags;
pub mod grid_tools;
pub mod merge;
pub mod plot;
mod render_cmd;
pub mod report;
pub mod sweep;
pub mod view;

use std::io::Write;

pub use render_cmd::{RenderJob, run_render};

const USAGE: &str = "\
gridtrace: a ray tracer for the MIT 6.837 scene format

usage:
  gridtrace demo [-output demo.png]            render the bundled example scene
  gridtrace -input scene.txt -size 200 200 -output out.tga [flags]
  gridtrace --help                             every flag

The course's own command lines work as they are (the word `raytracer` in front
is accepted too).
";

/// A subcommand: how it is called and what it does.
pub struct SubcommandSpec {
    pub usage: &'static str,
    pub help: &'static str,
}

const fn sub(usage: &'static str, help: &'static str) -> SubcommandSpec {
    SubcommandSpec { usage, help }
}

/// Every subcommand: `--help` and the README's table come from this list.
pub const SUBCOMMANDS: &[SubcommandSpec] = &[
    sub(
        "demo [render flags]",
        "the bundled scene (a torus mesh, a glossy and a glass sphere on a checkerboard floor under an area \
         light, seen through a thin lens): 512x384, 16 Sobol' samples per pixel and a Gaussian filter of sigma \
         0.5, -accel auto, 5 bounces, written to demo.png unless -output says otherwise",
    ),
    sub(
        "view MESH.obj|MESH.ply [--print-scene] [render flags]",
        "frames the mesh (seen from the front, right and above, filling 80% of the image) on a floor under two \
         lights and renders it to view.png unless -output says otherwise; --print-scene writes the scene it built",
    ),
    sub(
        "convert MESH.obj|MESH.ply OUT.ply [--ascii|--big-endian]",
        "writes the mesh as PLY, binary little-endian unless asked otherwise: the format that loads fastest",
    ),
    sub(
        "merge -output FRAME.png TILE.png...",
        "puts tiles rendered with -tile i/n back into their frame, after checking that they come from one scene \
         and one set of flags and cover it exactly once; prints their summed statistics",
    ),
    sub(
        "voxels -input F -grid NX NY NZ",
        "the grid as a modelling primitive: each cell opaque or empty, printed per z slice",
    ),
    sub(
        "march --bounds X0 Y0 Z0 X1 Y1 Z1 --cells NX NY NZ --origin X Y Z --direction X Y Z [--tmin T]",
        "the cells a ray visits (3DDDA), one line each: i j k, entry and exit t, the normal of the entry face",
    ),
    sub(
        "sweep -input F -size W H [--from 1 --to 64] [--repeat 3] [--csv F] [--svg F] [render flags]",
        "renders over a range of grid resolutions (cubic and shaped to the scene box) and writes a CSV and a \
         plot of time, intersections per ray and cells per ray, the fastest marked",
    ),
    sub(
        "report -input F -size W H -output report.html [--brute-limit 60] [--sweep-from 2 --sweep-to 64] \
         [--repeat 3] [render flags]",
        "renders the scene with brute force (if an eighth-size render says it takes under the limit in \
         seconds), the grid at the course's size (-grid, or 10x10x10) and at auto, the nested grid, the octree \
         and the BVH (the best of --repeat runs each), sweeps the grid's size, and writes one self-contained HTML page: the picture, a table of \
         build time, memory, tests and cells per ray, render time and speed-up, each structure's cost image \
         and the sweep plot",
    ),
    sub(
        "converge -input F -size W H [--spp 1,4,16,64,256] [--reference-spp 4096] [--csv F] [--svg F] \
         [render flags]",
        "renders with the random, jittered and Sobol' samplers at each count and writes the RMS error against a \
         many-sample reference as a CSV and a log-log plot, each sampler's fitted slope in the legend",
    ),
    sub(
        "bench --obj MESH.obj --rays FILE.rays [--accel KIND] [--grid auto|NX,NY,NZ] [--query closest|any] \
         [--threads N] [--repeat R] [--pairs] [--packet N] [--kernel NAME] [--octree-leaf N] [--octree-depth D]",
        "traces a ray file written by embree_bench --write-rays; prints key=value lines (build, trace per thread \
         count, memory) with mismatches against Embree's hits; --kernel times one copy of the walks",
    ),
    sub(
        "contact-sheet --scenes DIR [-output F] [--keep DIR]",
        "runs every course command line of assignments 1 to 7 and tiles their images, labelled, into one PNG",
    ),
];

/// The subcommands as a Markdown table, for the README.
pub fn subcommand_table() -> String {
    let mut out = String::from("| command | what it does |\n|---|---|\n");
    for c in SUBCOMMANDS {
        out += &format!("| `gridtrace {}` | {} |\n", c.usage.replace('|', "\\|"), c.help);
    }
    out
}

fn help() -> String {
    let mut s = String::from(USAGE);
    s.push_str("\nrender flags (also spelled --name, with - or _):\n");
    for f in args::FLAGS {
        let left = format!("-{} {}", f.name, f.values);
        s.push_str(&format!("  {left:<36} {}\n", f.help));
    }
    s.push_str("\nsubcommands:\n");
    for c in SUBCOMMANDS {
        s.push_str(&format!("  gridtrace {}\n      {}\n", c.usage, c.help));
    }
    s.push_str(EXIT_CODES);
    s
}

const EXIT_CODES: &str = "
exit codes: 0 success; 2 the user's error (a bad scene, flag or input file), nothing written;
            1 any other failure (an output that could not be written, an internal error);
            3 -time_limit ran out; 130 stopped by SIGINT or SIGTERM, nothing written
";

/// Runs the program with the arguments after the program name; returns the
/// process exit code.
pub fn run(argv: &[String]) -> i32 {
    let mut words: &[String] = argv;
    if words.first().map(String::as_str) == Some("raytracer") {
        words = &words[1..];
    }
    let outcome = match words.first().map(String::as_str) {
        None => {
            eprint!("{USAGE}");
            return 2;
        }
        Some("-h" | "--help" | "-help" | "help") => {
            print!("{}", help());
            return 0;
        }
        Some("--version" | "-version") => {
            println!("gridtrace {}", env!("CARGO_PKG_VERSION"));
            return 0;
        }
        Some("demo") => render_cmd::run_demo(&words[1..]),
        Some("contact-sheet") => contact_sheet::run_contact_sheet(&words[1..]),
        Some("voxels") => grid_tools::run_voxels(&words[1..]),
        Some("march") => grid_tools::run_march(&words[1..]),
        Some("sweep") => sweep::run_sweep(&words[1..]),
        Some("report") => report::run_report(&words[1..]),
        Some("converge") => converge::run_converge(&words[1..]),
        Some("view") => view::run_view(&words[1..]),
        Some("convert") => convert::run_convert(&words[1..]),
        Some("merge") => merge::run_merge(&words[1..]),
        Some("bench") => bench::run_bench(&words[1..]),
        Some(_) => args::parse_render_args(words).and_then(|a| run_render(&RenderJob::from_args(a)?)),
    };
    match outcome {
        Ok(()) => 0,
        Err(e) => {
            let _ = std::io::stdout().flush();
            eprintln!("gridtrace: {e}");
            e.exit_code()
        }
    }
}
