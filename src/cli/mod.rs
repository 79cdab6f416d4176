//! The command-line front end: subcommands, the course's render flags, and
//! the mapping of every outcome to an exit code (0 success, 2 user error).

pub mod args;
pub mod bench;
pub mod contact_sheet;
pub mod grid_tools;
mod render_cmd;
pub mod sweep;

use crate::error::Error;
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

const SUBCOMMANDS: &str = "
subcommands:
  demo [render flags]                      the bundled scene (640x480, grid auto, 5 bounces); -output demo.png
  voxels -input F -grid NX NY NZ           the grid as a modelling primitive: occupancy per z slice, as text
  march --bounds X0 Y0 Z0 X1 Y1 Z1 --cells NX NY NZ --origin X Y Z --direction X Y Z
                                           the cells a ray visits (3DDDA), one line each
  sweep -input F -size W H [--from 1 --to 64] [--repeat 3] [--csv F] [--svg F] [render flags]
                                           time, intersections/ray, cells/ray against grid resolution
  bench --obj MESH.obj --rays FILE.rays [--accel linear|grid|nested|bvh] [--grid auto|NX,NY,NZ]
        [--query closest|any] [--threads N] [--repeat R] [--pairs] [--kernel NAME]
                                           trace an embree_bench ray file; key=value figures, mismatches;
                                           --kernel: one copy of the walks (BVH avx512-8|avx2-8|sse-4, grid avx512|sse)
  contact-sheet --scenes DIR [-output F]   every course command line, tiled into one labelled PNG
";

fn help() -> String {
    let mut s = String::from(USAGE);
    s.push_str("\nrender flags (also spelled --name, with - or _):\n");
    for f in args::FLAGS {
        let left = format!("-{} {}", f.name, f.values);
        s.push_str(&format!("  {left:<36} {}\n", f.help));
    }
    s.push_str(SUBCOMMANDS);
    s
}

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
        Some("bench") => bench::run_bench(&words[1..]),
        Some(_) => args::parse_render_args(words).and_then(|a| run_render(&RenderJob::from_args(a)?)),
    };
    match outcome {
        Ok(()) => 0,
        Err(e) => {
            let _ = std::io::stdout().flush();
            eprintln!("gridtrace: {e}");
            exit_code(&e)
        }
    }
}

/// Every error the library reports is the user's to fix.
fn exit_code(_e: &Error) -> i32 {
    2
}
