//! `impala-lm maze`: print one labmaze 1.0.6 `RandomMaze` (entity layer, a blank line,
//! variations layer), so any maze the world uses can be looked at or diffed against labmaze.

use anyhow::bail;
use maze::{MazeError, MazeParams};

/// Flags mirror labmaze's `RandomMaze` arguments; every default is labmaze's.
#[derive(clap::Args)]
pub struct Args {
    /// Rows (odd).
    #[arg(long, default_value_t = 11)]
    height: usize,
    /// Columns (odd).
    #[arg(long, default_value_t = 11)]
    width: usize,
    /// Stop placing rooms at this count; 0 = as many as fit.
    #[arg(long, default_value_t = 4)]
    max_rooms: usize,
    /// Smallest room side in cells.
    #[arg(long, default_value_t = 3)]
    room_min: usize,
    /// Largest room side in cells (at most min(height, width) − 1).
    #[arg(long, default_value_t = 5)]
    room_max: usize,
    /// Probability in [0, 1] of each extra doorway between regions.
    #[arg(long, default_value_t = 0.0)]
    extra_connection_probability: f64,
    /// Distinct room letters, 1..=26.
    #[arg(long, default_value_t = 26)]
    max_variations: usize,
    /// Draw doorways as `H`/`I` doors.
    #[arg(long)]
    doors: bool,
    /// Keep dead ends and horseshoe detours.
    #[arg(long)]
    no_simplify: bool,
    /// Spawn tokens per room (DeepMind Lab uses 5).
    #[arg(long, default_value_t = 0)]
    spawns_per_room: usize,
    /// Object tokens per room (DeepMind Lab uses 4).
    #[arg(long, default_value_t = 0)]
    objects_per_room: usize,
    /// Overlapping room proposals tolerated before room placement stops.
    #[arg(long, default_value_t = 1000)]
    retry_count: usize,
    /// Spawn token character.
    #[arg(long, default_value_t = 'P')]
    spawn_token: char,
    /// Object token character (DeepMind Lab uses `A`).
    #[arg(long, default_value_t = 'G')]
    object_token: char,
    /// Seed of mt19937_64: 0..2^64, or a negative int as labmaze's `random_seed` takes it.
    #[arg(long, value_parser = parse_seed, allow_negative_numbers = true)]
    seed: u64,
}

/// Accepts u64 seeds and negative i64 seeds (two's complement, as C++ converts labmaze's int).
fn parse_seed(s: &str) -> Result<u64, String> {
    s.parse::<u64>()
        .or_else(|_| s.parse::<i64>().map(|v| v as u64))
        .map_err(|_| {
            format!(
                "`{s}` is not a seed: give an integer in -2^63..2^64 (labmaze uses -2^31..2^31)"
            )
        })
}

/// The flag that sets a `MazeParams` field.
fn flag(field: &str) -> String {
    match field {
        "room_min_size" => "room-min".into(),
        "room_max_size" => "room-max".into(),
        other => other.replace('_', "-"),
    }
}

fn token(flag: &str, c: char) -> anyhow::Result<u8> {
    if !c.is_ascii() {
        bail!(
            "invalid --{flag} {c:?}: must be a printable ASCII character \
             other than '*' (wall) and ' ' (floor)"
        );
    }
    Ok(c as u8)
}

/// Builds the parameters, generates the maze and prints both layers.
pub fn run(args: Args) -> anyhow::Result<()> {
    let params = MazeParams {
        height: args.height,
        width: args.width,
        max_rooms: args.max_rooms,
        room_min_size: args.room_min,
        room_max_size: args.room_max,
        retry_count: args.retry_count,
        extra_connection_probability: args.extra_connection_probability,
        max_variations: args.max_variations,
        has_doors: args.doors,
        simplify: !args.no_simplify,
        spawns_per_room: args.spawns_per_room,
        spawn_token: token("spawn-token", args.spawn_token)?,
        objects_per_room: args.objects_per_room,
        object_token: token("object-token", args.object_token)?,
        random_seed: args.seed,
    };
    let maze = maze::generate(&params).map_err(|e| match &e {
        MazeError::Invalid {
            name,
            value,
            allowed,
        } => {
            anyhow::anyhow!("invalid --{} {value}: {allowed}", flag(name))
        }
    })?;
    print!("{}\n{}", maze.entity_layer(), maze.variations_layer());
    Ok(())
}
