//! Frame sequences: turntables, output names from a pattern, and shards.
//!
//! A pattern ([`crate::paths::expand`]) names the frame number as `{}`, `{:0N}` (zero-padded to
//! N digits) or `{frame}`: `out/frame-{:04}.png` → `out/frame-0007.png`. A shard `i/n` renders the frames
//! k with k mod n = i, so n independent processes (a Slurm array, a Kubernetes Indexed Job)
//! cover a sequence with no coordinator.

use std::path::PathBuf;
use std::time::Instant;

use crate::render::{DrawOptions, Prepared, Renderer, FRAMES_IN_FLIGHT};
use crate::{Error, Frame, Result, Scene};

/// Which frames of a sequence this process renders.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// This shard's index, 0-based.
    pub index: u32,
    /// How many shards share the sequence.
    pub count: u32,
}

impl Shard {
    /// Every frame.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parses `i/n` with 0 <= i < n.
    pub fn parse(s: &str) -> Result<Shard> {
        let bad = || Error::limit("shard", s, "i/n with 0 <= i < n, e.g. 0/4");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count) = (
            i.trim().parse::<u32>().map_err(|_| bad())?,
            n.trim().parse::<u32>().map_err(|_| bad())?,
        );
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// This shard's frames of a sequence of `frames`.
    pub fn frames(self, frames: u32) -> impl Iterator<Item = u32> {
        (self.index..frames).step_by(self.count as usize)
    }
}

/// The path of frame `k` under `pattern` ([`crate::paths::expand`], the frame number as `{}`,
/// `{:0N}` or `{frame}`), which must name the frame.
pub fn frame_path(pattern: &str, k: u32) -> Result<PathBuf> {
    use crate::paths::{expand, Field};
    let fields = |n: u64| [("", Field::Number(n)), ("frame", Field::Number(n))];
    let path = expand(pattern, &fields(k as u64))?;
    // A pattern without the frame would write every frame to one file.
    if expand(pattern, &fields(k as u64 + 1))? == path {
        return Err(Error::limit(
            "output pattern",
            pattern,
            "a {} or {:0N} placeholder for the frame number",
        ));
    }
    Ok(PathBuf::from(path))
}

/// A sequence as the command line asks for it: which frames this process renders (a
/// turntable's, an animation's range, one shard of them), where each is written, and how the
/// camera moves.
#[derive(Clone, Debug, PartialEq)]
pub struct SequencePlan {
    /// The frame numbers this process renders, in order.
    pub frames: Vec<u32>,
    /// The output pattern (see [`frame_path`]).
    pub pattern: String,
    /// The turntable's period: frame k orbits the camera by k/N of a turn.
    pub orbit: Option<u32>,
    /// This process's share.
    pub shard: Shard,
}

impl SequencePlan {
    /// The frames `range` (A..B, B excluded; default 0..N), of a `turntable` of N frames
    /// (none: the scene's animation alone), of `shard` (`i/n`, default all), written to
    /// `pattern` (default `frame-{:04}.png`). Checks the pattern and the numbers.
    pub fn new(
        turntable: Option<u32>,
        range: Option<(u32, u32)>,
        pattern: Option<String>,
        shard: Option<&str>,
    ) -> Result<SequencePlan> {
        if turntable == Some(0) {
            return Err(Error::limit("turntable frames", 0, "at least 1"));
        }
        let (first, end) = range.unwrap_or((0, turntable.unwrap_or(1)));
        let pattern = pattern.unwrap_or_else(|| "frame-{:04}.png".into());
        frame_path(&pattern, 0)?;
        let shard = shard.map_or(Ok(Shard::ALL), Shard::parse)?;
        let all: Vec<u32> = (first..end).collect();
        let frames = shard.frames(all.len() as u32).map(|i| all[i as usize]).collect();
        Ok(SequencePlan {
            frames,
            pattern,
            orbit: turntable,
            shard,
        })
    }

    /// The scene of the `i`-th frame of this plan: `scene`'s animation at that frame, and the
    /// camera orbited for a turntable.
    pub fn scene_at(&self, scene: &Scene, i: usize) -> Scene {
        let k = self.frames[i];
        let mut s = scene.at_frame(k);
        if let Some(n) = self.orbit {
            s.camera = scene.camera.orbit(k, n);
        }
        s
    }

    /// Where the `i`-th frame of this plan goes.
    pub fn path_of(&self, i: usize) -> Result<PathBuf> {
        frame_path(&self.pattern, self.frames[i])
    }

    /// Creates the folder the frames go to.
    pub fn create_folder(&self) -> Result<()> {
        match frame_path(&self.pattern, 0)?.parent() {
            Some(parent) if !parent.as_os_str().is_empty() => {
                std::fs::create_dir_all(parent).map_err(|source| Error::Io {
                    path: parent.to_path_buf(),
                    source,
                })
            }
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plan_takes_its_shard_of_the_range_and_orbits_per_frame() {
        let p = SequencePlan::new(Some(8), Some((2, 8)), Some("t/{}.png".into()), Some("1/2")).unwrap();
        assert_eq!(p.frames, vec![3, 5, 7]);
        assert_eq!(p.path_of(1).unwrap(), PathBuf::from("t/5.png"));
        let scene = Scene::lecture_sphere(4).unwrap();
        assert_eq!(p.scene_at(&scene, 0).camera, scene.camera.orbit(3, 8));
        assert_eq!(
            SequencePlan::new(Some(3), None, None, None).unwrap().frames,
            vec![0, 1, 2]
        );
        assert!(SequencePlan::new(Some(0), None, None, None).is_err());
        assert!(SequencePlan::new(Some(3), None, Some("no-placeholder.png".into()), None).is_err());
    }

    #[test]
    fn patterns_and_shards() {
        assert_eq!(
            frame_path("out/frame-{:04}.png", 7).unwrap(),
            PathBuf::from("out/frame-0007.png")
        );
        assert_eq!(frame_path("f{}.png", 12).unwrap(), PathBuf::from("f12.png"));
        assert!(frame_path("plain.png", 1).is_err());
        assert_eq!(frame_path("{frame:03}/{}.png", 7).unwrap(), PathBuf::from("007/7.png"));
        assert!(frame_path("{mode}-{}.png", 1).is_err());
        assert!(frame_path("{:04.png", 1).is_err());
        assert!(frame_path("{:x}.png", 1).is_err());
        let s = Shard::parse("1/3").unwrap();
        assert_eq!(s.frames(8).collect::<Vec<_>>(), vec![1, 4, 7]);
        for bad in ["3/3", "1", "a/2", "0/0", "-1/2"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
        // The shards of a sequence cover it exactly once.
        let mut all: Vec<u32> = (0..4).flat_map(|i| Shard { index: i, count: 4 }.frames(10)).collect();
        all.sort();
        assert_eq!(all, (0..10).collect::<Vec<_>>());
    }
}

/// How [`write_frames`] runs.
#[derive(Clone, Copy, Debug)]
pub struct WriteOptions<'a> {
    /// Encoding threads (at least 1).
    pub workers: usize,
    /// How each PNG is compressed.
    pub compression: crate::PngCompression,
    /// Set (by a Ctrl-C handler, say) to stop before the next frame: the frames already
    /// rendered are still written whole, and the run ends with [`Error::Interrupted`].
    pub stop: Option<&'a std::sync::atomic::AtomicBool>,
}

impl Default for WriteOptions<'_> {
    fn default() -> Self {
        let workers = std::thread::available_parallelism().map_or(2, |n| n.get()).min(4);
        WriteOptions {
            workers,
            compression: crate::PngCompression::default(),
            stop: None,
        }
    }
}

/// What [`write_frames`] did.
#[derive(Clone, Debug)]
pub struct WriteReport {
    /// Frames written.
    pub frames: usize,
    /// Wall time of the whole sequence.
    pub seconds: f64,
    /// Median submit-to-fence time of a frame, ms.
    pub render_ms: f64,
    /// Median PNG encode + write time of a frame, ms.
    pub encode_ms: f64,
    /// Encoding threads used.
    pub workers: usize,
}

fn median(v: &std::sync::Mutex<Vec<f64>>) -> f64 {
    crate::stats::median(v.lock().map(|v| v.clone()).unwrap_or_default()).unwrap_or(f64::NAN)
}

/// Renders the frames of `plan` from the prepared scene (uniforms from `plan.scene_at(scene,
/// i)`) and writes each as a PNG to `plan.path_of(i)`, atomically. By default two frames are
/// in flight and PNG encoding runs on worker threads fed through a channel of bounded
/// capacity, so host memory holds at most the frames in flight, the channel's and one frame
/// per worker. `done` is called after each file is written (from a worker thread). On an
/// error — an interruption (`options.stop`), the device or a write — the frames already
/// rendered are still written, then the first error is returned.
pub fn write_frames(
    renderer: &mut crate::Renderer,
    prepared: &mut crate::Prepared,
    plan: &SequencePlan,
    scene: &Scene,
    options: WriteOptions,
    done: &(dyn Fn() + Sync),
) -> Result<WriteReport> {
    let count = plan.frames.len();
    let scene_at = |i: usize| -> Result<Scene> {
        if options
            .stop
            .is_some_and(|s| s.load(std::sync::atomic::Ordering::SeqCst))
        {
            return Err(Error::Interrupted(format!(
                "stopped before frame {}; the frames before it are written",
                plan.frames[i]
            )));
        }
        Ok(plan.scene_at(scene, i))
    };
    let path_of = |i: usize| plan.path_of(i);
    use std::sync::Mutex;
    let started = std::time::Instant::now();
    let (render_ms, encode_ms) = (Mutex::new(Vec::new()), Mutex::new(Vec::new()));
    let save = |i: usize, frame: crate::Frame| -> Result<()> {
        let t = std::time::Instant::now();
        frame.save_png_with(&path_of(i)?, options.compression)?;
        if let Ok(mut v) = encode_ms.lock() {
            v.push(t.elapsed().as_secs_f64() * 1e3);
        }
        done();
        Ok(())
    };
    let workers = options.workers.max(1);
    {
        let (tx, rx) = std::sync::mpsc::sync_channel::<(usize, crate::Frame)>(workers);
        let rx = Mutex::new(rx);
        let failed: Mutex<Option<Error>> = Mutex::new(None);
        let rendered = std::thread::scope(|s| {
            for _ in 0..workers {
                s.spawn(|| loop {
                    let job = rx.lock().ok().and_then(|r| r.recv().ok());
                    let Some((i, frame)) = job else { break };
                    if let Err(e) = save(i, frame) {
                        if let Ok(mut f) = failed.lock() {
                            f.get_or_insert(e);
                        }
                    }
                });
            }
            let result = renderer.render_sequence(prepared, count, &mut |i| scene_at(i), &mut |i, frame| {
                if let Ok(mut v) = render_ms.lock() {
                    v.push(frame.gpu_wall.as_secs_f64() * 1e3);
                }
                if failed.lock().map(|f| f.is_some()).unwrap_or(false) {
                    return Err(Error::Internal("an encoding worker failed".into()));
                }
                tx.send((i, frame))
                    .map_err(|_| Error::Internal("encoding workers stopped".into()))
            });
            drop(tx);
            result
        });
        if let Some(e) = failed.into_inner().ok().flatten() {
            return Err(e);
        }
        rendered?;
    }
    Ok(WriteReport {
        frames: count,
        seconds: started.elapsed().as_secs_f64(),
        render_ms: median(&render_ms),
        encode_ms: median(&encode_ms),
        workers,
    })
}

impl Renderer {
    /// Renders `count` frames of `p`, frame k with the uniforms of `scene_for(k)` (which must
    /// have the objects `p` was prepared from), keeping [`FRAMES_IN_FLIGHT`] frames in flight:
    /// frame k+1 renders while frame k is read back and handed to `on_frame`, in order. Host
    /// memory holds at most one frame per slot. On an error every submitted frame is waited for
    /// before it is returned.
    pub fn render_sequence(
        &mut self,
        p: &mut Prepared,
        count: usize,
        scene_for: &mut dyn FnMut(usize) -> Result<Scene>,
        on_frame: &mut dyn FnMut(usize, Frame) -> Result<()>,
    ) -> Result<()> {
        let mut pending: [Option<(usize, Instant)>; FRAMES_IN_FLIGHT] = [None; FRAMES_IN_FLIGHT];
        let options = DrawOptions::default();
        let mut run = |r: &mut Renderer, pending: &mut [Option<(usize, Instant)>; FRAMES_IN_FLIGHT]| -> Result<()> {
            // An error from `scene_for` (an interruption, say) stops submitting; the frames
            // already submitted are still delivered before it is returned.
            let mut stopped = None;
            for k in 0..count {
                let slot = k % FRAMES_IN_FLIGHT;
                if let Some((j, started)) = pending[slot].take() {
                    let frame = r.collect_frame(p, slot, options, started)?;
                    on_frame(j, frame)?;
                }
                // A frame's scene is checked as `update` checks it; a bad one stops the
                // sequence like an interruption.
                let checked = scene_for(k).and_then(|scene| {
                    p.check_update(&scene).map_err(|e| match e {
                        Error::Scene { path, message } => Error::Scene {
                            path,
                            message: format!("frame {k}: {message}"),
                        },
                        e => e,
                    })?;
                    Ok(scene)
                });
                let scene = match checked {
                    Ok(s) => s,
                    Err(e) => {
                        stopped = Some(e);
                        break;
                    }
                };
                p.write_uniforms(slot, &scene)?;
                pending[slot] = Some((k, r.submit_frame(p, slot, options)?));
            }
            // The rest, oldest first; each stays pending until it is collected, so that an
            // error on the way still waits for the ones behind it.
            let mut rest: Vec<(usize, usize)> = (pending.iter().enumerate())
                .filter_map(|(slot, job)| job.map(|(j, _)| (j, slot)))
                .collect();
            rest.sort();
            for (j, slot) in rest {
                let Some((_, started)) = pending[slot].take() else {
                    continue;
                };
                let frame = r.collect_frame(p, slot, options, started)?;
                on_frame(j, frame)?;
            }
            stopped.map_or(Ok(()), Err)
        };
        let result = run(self, &mut pending);
        if result.is_err() {
            for (slot, job) in pending.iter().enumerate() {
                if job.is_some() {
                    let _ = self.wait_frame(slot);
                }
            }
        }
        result
    }
}
