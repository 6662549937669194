//! `curio scene check FILE` and `curio scene show NAME`, and reading `curio plan --scene FILE`:
//! the command-line face of scene files (`curio_sims::scene_file`).

use crate::CliError;
use crate::run::PlanArgs;
use curio::Profile;
use curio_rapier::run::{SceneSource, start_seed};
use curio_sims::TaskOptions;
use curio_sims::scene_file::{BUILTIN, builtin_file};
use std::path::PathBuf;
use std::process::ExitCode;

/// `curio scene …`.
#[derive(Debug, clap::Subcommand)]
pub enum SceneCommand {
    /// Validate a scene file and print its task's dimensions under both profiles.
    Check {
        /// The scene file (TOML).
        file: PathBuf,
    },
    /// Print a built-in task's scene file, a starting point for one's own.
    Show {
        /// Built-in task name (see `curio tasks`).
        name: String,
    },
}

/// Runs `curio scene …`.
pub fn command(cmd: &SceneCommand) -> Result<ExitCode, CliError> {
    match cmd {
        SceneCommand::Show { name } => {
            let text = builtin_file(name).ok_or_else(|| {
                CliError::Input(format!(
                    "no built-in scene '{name}'; built-in scenes: {}",
                    BUILTIN.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
                ))
            })?;
            print!("{text}");
            Ok(ExitCode::SUCCESS)
        }
        SceneCommand::Check { file } => {
            let source = SceneSource::read(file).map_err(CliError::Input)?;
            for profile in [Profile::Paper, Profile::Reference] {
                let spec = source.load(&TaskOptions::profile(profile)).map_err(CliError::Input)?;
                // The engine builds it and the sampler finds a start state: what `curio plan` needs first.
                let mut sim =
                    curio_rapier::RapierSim::new(spec.clone()).map_err(|e| CliError::Input(format!("{}: {e}", file.display())))?;
                sim.start_state(start_seed(0)).map_err(|e| CliError::Input(format!("{}: start state: {e}", file.display())))?;
                if profile == Profile::Paper {
                    println!(
                        "{}: task '{}': {} bodies, {} joints, {} objects, {} observed",
                        file.display(),
                        spec.name,
                        spec.scene.bodies.len(),
                        spec.scene.joints.len(),
                        spec.k(),
                        spec.observed.len()
                    );
                }
                println!("  {:<9} state {:>4}  action {:>3}", profile.name(), spec.obs_dim(), spec.action_dim());
                if profile == Profile::Paper {
                    reach_line(&source, &spec)?;
                }
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// Prints which arm the file names, where its base stands and whether it reaches the placement
/// region and the objects' starts (the check `curio plan` makes with the arm): an error when it
/// reaches none of one, a warning on stderr per region it misses part of.
fn reach_line(source: &SceneSource, spec: &curio_sims::TaskSpec) -> Result<(), CliError> {
    let arm = curio_rapier::run::task_arm(spec, None).map_err(CliError::Input)?;
    let warnings = source.check_reach(spec, &arm).map_err(CliError::Input)?;
    let name = spec.robot.urdf.as_ref().map_or_else(|| "iiwa14".to_string(), |u| format!("urdf '{}'", u.path.display()));
    let centre = spec.base_xy().map(f64::from);
    let r = curio_sims::scene_file::placement_reach(&spec.reach, centre, arm.base_anchor(), arm.reach());
    let verdict = if r.partly_unreachable() { "reaches part of the placement region" } else { "reaches the placement region" };
    let b = spec.robot.base;
    let base = if b == curio_sims::RobotBase::ORIGIN {
        String::new()
    } else {
        format!(", base at [{}, {}, {}] yaw {}", b.at[0], b.at[1], b.at[2], b.yaw)
    };
    println!(
        "  arm       {name}, {} joints, scale {}{base}: reach {:.3} m, {verdict} ({:.3}–{:.3} m away)",
        arm.dof(),
        spec.robot.scale,
        r.reach,
        r.nearest,
        r.farthest
    );
    for w in warnings {
        eprintln!("warning: {w}");
    }
    Ok(())
}

/// For `curio plan --scene FILE`: reads the file once into `args.scene_source` and names the run
/// after its task (run folder `runs/<name>-seed<seed>`, run.json's `task`).
pub fn resolve(args: &mut PlanArgs) -> Result<(), CliError> {
    let Some(path) = &args.scene else { return Ok(()) };
    let source = SceneSource::read(path).map_err(CliError::Input)?;
    let spec = source.load(&TaskOptions::profile(args.profile)).map_err(CliError::Input)?;
    args.task = spec.name;
    args.scene_source = Some(source);
    Ok(())
}
