//! The simulator: a settled pile scene and the robot's sensors over it.
//!
//! What a policy may see goes through [`Simulator::observe`], [`Simulator::square_scan`],
//! [`Simulator::rfid_reads`], [`Simulator::catalog`], [`Simulator::target_spec`] and
//! [`Simulator::execute`](crate::grasp); the ground truth only through [`Simulator::truth`] and
//! [`Simulator::instances`], for evaluation and oracle code.

use crate::convert;
use crate::d4xx::apply_d4xx;
use crate::dressing::SensorModel;
use crate::error::SimError;
use crate::fault::{FaultInjector, FaultSpec, MAX_FRAME_RETRIES};
use crate::mesh::MeshLibrary;
use crate::physics::{FALLEN_Z_M, Physics, STATIC_USER_DATA, Spawn};
use crate::render::{Raster, RenderItem, TablePlane, Window, id_pixels_in_window, rasterize};
use crate::robot::{MotionClock, ScanPlan};
use crate::scenario::{Burial, NearestTag, SEEN_TARGET_PX, ScenarioSpec};
use crate::sensor::{TABLE_RGB, apply_sensor, hsv_to_rgb};
use crate::shapes::{ItemShape, LocalMesh};
use crate::truth::{ObjectTruth, PoseTruth, TagTruth, Truth};
use fusebot_core::gripper::GripperSpec;
use fusebot_core::io::scan_config::DEFAULT_RESOLUTION;
use fusebot_core::io::{ScanConfig, TargetSpec};
use fusebot_core::rf::RfidRead;
use fusebot_core::rf::model::ReaderModel;
use fusebot_core::{
    BoxDims, CameraPose, Catalog, CatalogItem, DepthImage, Epc, GridSpec, Intrinsics, Observation,
    PointWorld,
};
use nalgebra::Point3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::glamx::{Pose3, Quat, Vec3};
use rapier3d::prelude::{ColliderHandle, RigidBodyHandle};
use std::f32::consts::PI;

/// Colour of the target (8-bit RGB): red, as in the paper's setup.
pub const TARGET_RGB: [u8; 3] = [205, 28, 32];

/// An item in the scene.
#[derive(Debug, Clone)]
pub(crate) struct SimObject {
    /// 1-based id (the instance image's value).
    pub id: u16,
    pub shape: ItemShape,
    pub mesh: LocalMesh,
    pub body: RigidBodyHandle,
    pub collider: ColliderHandle,
    pub color: [u8; 3],
    pub pile: usize,
    /// The tag: EPC, position in the body's local frame (metres), phase offsets per channel.
    pub tag: Option<(Epc, [f64; 3], Vec<f64>)>,
    /// False once lifted out of the scene or fallen off the table.
    pub present: bool,
    /// `T_world_body` when it left the scene.
    pub pose_when_removed: Option<Pose3>,
}

/// A simulated episode's world. A clone is the same world at the same moment, random streams
/// included: it runs the same episode as the original would.
#[derive(Debug, Clone)]
pub struct Simulator {
    pub(crate) spec: ScenarioSpec,
    pub(crate) physics: Physics,
    pub(crate) objects: Vec<SimObject>,
    /// Index of the target in `objects` (the target is always id 1).
    pub(crate) target: usize,
    pub(crate) intrinsics: Intrinsics,
    pub(crate) reader: ReaderModel,
    pub(crate) sensor_rng: ChaCha8Rng,
    pub(crate) rfid_rng: ChaCha8Rng,
    pub(crate) grasp_rng: ChaCha8Rng,
    /// The D4xx sensor model's stream (drawn from only with `[dressing] sensor = "d4xx"`).
    pub(crate) dressing_rng: ChaCha8Rng,
    /// The scenario's injected faults (nothing happens with none).
    pub(crate) faults: FaultInjector,
    pub(crate) clock: MotionClock,
    pub(crate) attempts: usize,
    pub(crate) settle_steps: usize,
    /// Items the `paper` burial laid over the target.
    pub(crate) covers_laid: Option<usize>,
    /// Tray walls and dressing pieces: surface and `T_world_wall`, rendered as table (id 0).
    pub(crate) walls: Vec<(LocalMesh, Pose3)>,
    /// The robot's gripper: its jaws and the slip and load limits of its grasps.
    pub(crate) gripper: GripperSpec,
    /// The square scan already made ([`Simulator::scanned`]): the next [`Simulator::square_scan`]
    /// returns it instead of scanning.
    pub(crate) recorded_scan: Option<Box<ScanResult>>,
}

/// Why a drawn scene was thrown away (it is re-drawn).
pub(crate) enum Draw {
    Reject(String),
    Fatal(SimError),
}

impl From<SimError> for Draw {
    fn from(e: SimError) -> Self {
        Self::Fatal(e)
    }
}

/// SplitMix64: independent sub-seeds from one seed.
fn sub_seed(seed: u64, stream: u64) -> u64 {
    let mut z = seed
        .wrapping_add(stream.wrapping_mul(0x9E37_79B9_7F4A_7C15))
        .wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

pub(crate) fn random_rotation<R: Rng + ?Sized>(rng: &mut R) -> Quat {
    // Shoemake's uniform quaternion.
    let (u1, u2, u3): (f32, f32, f32) = (rng.random(), rng.random(), rng.random());
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    Quat::from_xyzw(
        a * (2.0 * PI * u2).sin(),
        a * (2.0 * PI * u2).cos(),
        b * (2.0 * PI * u3).sin(),
        b * (2.0 * PI * u3).cos(),
    )
    .normalize()
}

pub(crate) fn bounding_radius(mesh: &LocalMesh) -> f32 {
    mesh.vertices
        .iter()
        .map(|v| Vec3::from_array(*v).length())
        .fold(0.0, f32::max)
}

impl Simulator {
    /// Draws a scene for `spec` (its `seed`), settles it, and re-draws it until it satisfies the
    /// scenario (the target fully occluded from every scan view when asked, the nearest-tag
    /// category). Same spec ⇒ the same scene, bit for bit.
    pub fn new(spec: &ScenarioSpec) -> Result<Self, SimError> {
        spec.validate()?;
        let meshes = match &spec.meshes.dir {
            Some(d) if spec.meshes.fraction > 0.0 => Some(MeshLibrary::load_dir(d)?),
            _ => None,
        };
        let mut last = String::new();
        for attempt in 0..spec.max_attempts {
            match Self::draw(spec, attempt, meshes.as_ref()) {
                Ok(sim) => return Ok(sim),
                Err(Draw::Reject(why)) => last = why,
                Err(Draw::Fatal(e)) => return Err(e),
            }
        }
        Err(SimError::NoValidScene {
            attempts: spec.max_attempts,
            last_reason: last,
        })
    }

    fn draw(
        spec: &ScenarioSpec,
        attempt: usize,
        meshes: Option<&MeshLibrary>,
    ) -> Result<Self, Draw> {
        let mut rng = ChaCha8Rng::seed_from_u64(sub_seed(spec.seed, attempt as u64));
        let centres = pile_centres(spec, &mut rng)?;
        let mut physics = Physics::new(spec);
        physics.placing = true;
        let mut objects: Vec<SimObject> = Vec::new();
        let mut settle_steps = 0;

        // The target first, resting on the table at the first pile's centre.
        let target_shape = match spec.target.dims_m {
            Some(d) => ItemShape::with_dims(spec.target.shape, d, &mut rng),
            None => ItemShape::random_target(spec.target.shape, &mut rng),
        };
        let yaw = Quat::from_rotation_z(rng.random_range(0.0..2.0 * PI));
        // The target rests on its largest face.
        let rotation = yaw * resting_rotation(&target_shape);
        let mesh = target_shape.local_mesh();
        let lowest = lowest_z(&mesh, rotation);
        let mut c0 = centres[0];
        if spec.burial == Burial::Paper {
            // Somewhere in its pile, not always at the pile's centre.
            let r = 0.5 * spec.table.pile_radius_m as f32 * rng.random::<f32>().sqrt();
            let a = rng.random_range(0.0..2.0 * PI);
            c0 = [c0[0] + r * a.cos(), c0[1] + r * a.sin()];
        }
        add_object(
            &mut physics,
            &mut objects,
            target_shape,
            mesh,
            Spawn {
                position: Vec3::new(c0[0], c0[1], -lowest + 0.002),
                rotation,
            },
            TARGET_RGB,
            0,
        )?;
        let first: Vec<_> = objects.iter().map(|o| o.body).collect();
        settle_steps +=
            physics.settle(&first, spec.physics.max_settle_steps, "placing the target")?;

        // Distractors into the piles, round robin from a shuffled assignment.
        let mut assignment: Vec<usize> = (0..spec.distractors).map(|i| i % spec.piles).collect();
        for i in (1..assignment.len()).rev() {
            assignment.swap(i, rng.random_range(0..=i));
        }
        let mut covers_laid = None;
        if spec.burial == Burial::Paper {
            let walls = wall_meshes(spec);
            let intrinsics = Intrinsics::d415_default();
            let viewer = crate::burial::Viewer {
                spec,
                intrinsics: &intrinsics,
                walls: &walls,
            };
            let mut draw_shape = |rng: &mut ChaCha8Rng| {
                ItemShape::random_distractor(rng, meshes, spec.meshes.fraction)
            };
            let in_target_pile = assignment.iter().filter(|&&p| p == 0).count();
            let (steps, used) = crate::burial::build_target_pile(
                &mut physics,
                &mut objects,
                &viewer,
                in_target_pile,
                &mut rng,
                &mut draw_shape,
            )?;
            settle_steps += steps;
            covers_laid = Some(used);
            assignment.retain(|&p| p != 0);
        }
        // The first drops of the target's pile land on the target's footprint, to bury it.
        let (fp_lo, fp_hi) = footprint(&physics, &objects[0]);
        let mut onto_target = if spec.burial == Burial::Deep {
            (2 * spec.distractors / spec.piles / 3).clamp(2, 14)
        } else {
            0
        };
        let mut covers = if spec.fully_occluded && spec.burial == Burial::Deep {
            cover_strips(fp_lo, fp_hi, &mut rng)
        } else {
            Vec::new()
        };
        covers.reverse();
        for pile in assignment {
            let mut shape = ItemShape::random_distractor(&mut rng, meshes, spec.meshes.fraction);
            let mut cover_xy = None;
            if pile == 0
                && let Some((strip, xy)) = covers.pop()
            {
                shape = strip;
                cover_xy = Some(xy);
            }
            let cover = cover_xy.is_some();
            let xy = if let Some(xy) = cover_xy {
                xy
            } else if pile == 0 && onto_target > 0 {
                onto_target -= 1;
                [
                    rng.random_range(fp_lo[0]..=fp_hi[0]),
                    rng.random_range(fp_lo[1]..=fp_hi[1]),
                ]
            } else {
                let r = spec.table.pile_radius_m as f32 * rng.random::<f32>().sqrt();
                let a = rng.random_range(0.0..2.0 * PI);
                [
                    centres[pile][0] + r * a.cos(),
                    centres[pile][1] + r * a.sin(),
                ]
            };
            let rotation = if cover {
                Quat::IDENTITY
            } else {
                random_rotation(&mut rng)
            };
            drop_item(
                &mut physics,
                &mut objects,
                spec,
                shape,
                xy,
                rotation,
                pile,
                &mut rng,
            )?;
            settle_steps += spec.physics.steps_between_drops;
        }
        let bodies: Vec<_> = objects.iter().map(|o| o.body).collect();
        settle_steps += physics
            .settle(&bodies, spec.physics.max_settle_steps, "settling the piles")
            .map_err(|e| Draw::Reject(e.to_string()))?;
        remove_fallen(&mut physics, &mut objects, &spec.table.half_extent_m);
        physics.placing = false;
        let handles: Vec<_> = objects
            .iter()
            .filter(|o| o.present)
            .map(|o| (o.body, rolls(&o.shape)))
            .collect();
        physics.set_damping(&handles, false);
        if !objects[0].present {
            return Err(Draw::Reject("the target fell off the table".into()));
        }

        // Tags by the nearest-tag category.
        let touching: Vec<usize> = physics
            .touching(objects[0].collider)
            .into_iter()
            .filter(|u| *u != STATIC_USER_DATA)
            .map(|u| u as usize)
            .filter(|&i| objects[i].present)
            .collect();
        let tagged = choose_tagged(spec, &objects, &touching, &mut rng)?;
        let reader = ReaderModel::default();
        let mut to_tag = tagged;
        if spec.target.tagged {
            to_tag.insert(0, 0);
        }
        for i in to_tag {
            objects[i].tag = Some(draw_tag(&objects[i].mesh, &reader, &mut rng));
        }

        let mut sim = Self::assemble(spec, physics, objects, reader, attempt + 1, settle_steps);
        sim.covers_laid = covers_laid;
        if spec.fully_occluded {
            // From the untilted square scan: the pile is hidden as one arranges it, looking
            // from above; tilted views (`dressing.view_tilt_deg`) may see more of it.
            for (k, pose) in ScanPlan::square(&spec.scan).camera_poses.iter().enumerate() {
                let seen = sim.target_pixels(pose);
                if seen >= SEEN_TARGET_PX {
                    return Err(Draw::Reject(format!(
                        "{seen} target pixels visible from scan view {k}"
                    )));
                }
            }
        }
        Ok(sim)
    }

    fn assemble(
        spec: &ScenarioSpec,
        physics: Physics,
        objects: Vec<SimObject>,
        reader: ReaderModel,
        attempts: usize,
        settle_steps: usize,
    ) -> Self {
        let tags: Vec<Epc> = objects
            .iter()
            .filter_map(|o| o.tag.as_ref().map(|(e, _, _)| e.clone()))
            .collect();
        Self {
            spec: spec.clone(),
            physics,
            objects,
            target: 0,
            intrinsics: Intrinsics::d415_default(),
            reader,
            sensor_rng: ChaCha8Rng::seed_from_u64(sub_seed(spec.seed, 1 << 32)),
            rfid_rng: ChaCha8Rng::seed_from_u64(sub_seed(spec.seed, (1 << 32) + 1)),
            grasp_rng: ChaCha8Rng::seed_from_u64(sub_seed(spec.seed, (1 << 32) + 2)),
            dressing_rng: ChaCha8Rng::seed_from_u64(sub_seed(spec.seed, (1 << 32) + 8)),
            faults: FaultInjector::new(spec.faults, &tags, |k| {
                sub_seed(spec.seed, (1 << 32) + 16 + k)
            }),
            clock: MotionClock::new(
                spec.timing.clone(),
                Point3::new(0.0, 0.0, spec.scan.height_m),
            ),
            attempts,
            settle_steps,
            covers_laid: None,
            walls: wall_meshes(spec),
            gripper: GripperSpec::default(),
            recorded_scan: None,
        }
    }

    /// The same world after its square scan, the scan's result kept for the next
    /// [`Simulator::square_scan`], which returns it. A copy then starts its episode without rendering
    /// the scan again and runs exactly as if it had scanned itself (the benchmark's trials of
    /// one scene share its scan this way).
    pub fn scanned(mut self) -> Result<Self, SimError> {
        let scan = self.square_scan()?;
        self.recorded_scan = Some(Box::new(scan));
        Ok(self)
    }

    /// The same scene grasped with `gripper` (its jaws, slip and load limits) instead of the
    /// default Robotiq 2F-85. The scene itself does not depend on the gripper. Errors name the
    /// first `[gripper]` field out of range.
    pub fn with_gripper(mut self, gripper: GripperSpec) -> Result<Self, SimError> {
        gripper.check().map_err(SimError::Gripper)?;
        self.gripper = gripper;
        Ok(self)
    }

    /// The gripper the simulator's grasps are executed with.
    pub fn gripper(&self) -> &GripperSpec {
        &self.gripper
    }

    /// A hand-arranged scene (for tests and scripted demos): `items[0]` is the target; each item
    /// starts at its pose and the scene settles. Only the spec's table, camera, physics and
    /// timing sections apply; tagged items get a tag at a random surface point.
    pub fn arranged(spec: &ScenarioSpec, items: &[ArrangedItem]) -> Result<Self, SimError> {
        if items.is_empty() {
            return Err(SimError::Spec(crate::scenario::SpecError {
                field: "items".into(),
                value: "[]".into(),
                reason: "an arranged scene needs at least the target".into(),
            }));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(sub_seed(spec.seed, u64::MAX));
        let mut physics = Physics::new(spec);
        let mut objects = Vec::new();
        for (i, it) in items.iter().enumerate() {
            let color = if i == 0 {
                TARGET_RGB
            } else {
                hsv_to_rgb(60.0 + 37.0 * i as f64, 0.6, 0.8)
            };
            let p = it.position_world;
            add_object(
                &mut physics,
                &mut objects,
                it.shape.clone(),
                it.shape.local_mesh(),
                Spawn {
                    position: convert::to_vec3(p),
                    rotation: Quat::from_rotation_z(it.yaw_rad as f32),
                },
                color,
                0,
            )?;
        }
        let bodies: Vec<_> = objects.iter().map(|o| o.body).collect();
        let steps = physics.settle(
            &bodies,
            spec.physics.max_settle_steps,
            "settling an arranged scene",
        )?;
        remove_fallen(&mut physics, &mut objects, &spec.table.half_extent_m);
        let reader = ReaderModel::default();
        for (o, it) in objects.iter_mut().zip(items) {
            if it.tagged {
                o.tag = Some(draw_tag(&o.mesh, &reader, &mut rng));
            }
        }
        Ok(Self::assemble(spec, physics, objects, reader, 1, steps))
    }

    /// Removes the item with truth id `id` from the scene and re-settles (oracle and test code:
    /// a policy acts only through [`Simulator::execute`]). Returns whether it was present.
    pub fn remove_object(&mut self, id: u16) -> Result<bool, SimError> {
        match self.objects.iter().position(|o| o.id == id && o.present) {
            Some(i) => self.remove_and_settle(i).map(|_| true),
            None => Ok(false),
        }
    }

    /// The scenario this scene was drawn for.
    pub fn spec(&self) -> &ScenarioSpec {
        &self.spec
    }

    /// The camera's intrinsics.
    pub fn intrinsics(&self) -> &Intrinsics {
        &self.intrinsics
    }

    /// The square scan of the scenario, its views tilted by the dressing's `view_tilt_deg`.
    pub fn scan_plan(&self) -> ScanPlan {
        crate::dressing::scan_plan(&self.spec)
    }

    /// Renders every frame from now on with intrinsics `k` (a camera mode of another
    /// resolution, e.g. [`crate::sensor::d4xx_intrinsics`]); the scene is unchanged. The scene
    /// was drawn (and the target's occlusion checked) at the default 640×480.
    pub fn set_intrinsics(&mut self, k: Intrinsics) {
        self.intrinsics = k;
    }

    /// Seconds of robot time spent so far (travel, scans, grasps).
    pub fn elapsed_s(&self) -> f64 {
        self.clock.elapsed_s()
    }

    /// Physics steps taken to build the scene (drops and settling).
    pub fn settle_steps(&self) -> usize {
        self.settle_steps
    }

    fn render_items(&self) -> Vec<RenderItem<'_>> {
        render_items_of(&self.objects, &self.physics, &self.walls)
    }

    fn table_plane(&self) -> TablePlane {
        TablePlane {
            half_extent_m: self.spec.table.half_extent_m.map(|h| h as f32),
        }
    }

    pub(crate) fn raster(&self, pose: &CameraPose) -> Raster {
        rasterize(
            &self.render_items(),
            Some(&self.table_plane()),
            &self.intrinsics,
            pose,
        )
    }

    fn palette(&self) -> Vec<[u8; 3]> {
        let mut p = vec![TABLE_RGB; self.objects.len() + 1];
        for o in &self.objects {
            p[o.id as usize] = o.color;
        }
        p
    }

    /// Renders one RGB-D frame from `pose` (`T_world_camera`) with sensor noise, without moving
    /// the arm or advancing the clock.
    pub fn capture(&mut self, pose: &CameraPose) -> Observation {
        let raster = self.raster(pose);
        self.observation_from(&raster, pose)
    }

    fn observation_from(&mut self, raster: &Raster, pose: &CameraPose) -> Observation {
        let palette = self.palette();
        let (mut depth, color) =
            apply_sensor(raster, &palette, &self.spec.camera, &mut self.sensor_rng);
        if self.spec.dressing.sensor == SensorModel::D4xx {
            apply_d4xx(
                raster,
                &palette,
                &self.spec.dressing.d4xx,
                self.spec.camera.edge_threshold_m,
                &self.intrinsics,
                &mut depth,
                &mut self.dressing_rng,
            );
        }
        self.faults.punch_holes(&mut depth);
        Observation {
            depth,
            color: Some(color),
            intrinsics: self.intrinsics.clone(),
            pose: *pose,
        }
    }

    /// Moves the wrist camera to `pose` (`T_world_camera`) and takes one RGB-D frame; the clock
    /// advances by the travel time and one scan stop. A frame lost to the scenario's
    /// `dropped_frames` fault is taken again (another stop's wait), at most
    /// [`MAX_FRAME_RETRIES`] times; then the frame has no depth readings.
    /// [`Simulator::frames_dropped`] counts the lost frames.
    pub fn observe(&mut self, pose: &CameraPose) -> Observation {
        self.clock.move_to(pose.centre_world());
        let mut retries = 0;
        loop {
            self.clock.wait(self.spec.timing.scan_stop_s);
            let obs = self.capture(pose);
            if !self.faults.drops_frame() {
                return obs;
            }
            if retries == MAX_FRAME_RETRIES {
                return Observation {
                    depth: DepthImage::empty(obs.depth.width(), obs.depth.height()),
                    color: None,
                    ..obs
                };
            }
            retries += 1;
        }
    }

    /// Frames lost so far to the `dropped_frames` fault, in the scan and since (a robot knows
    /// when its camera gave no frame).
    pub fn frames_dropped(&self) -> u64 {
        self.faults.frames_dropped()
    }

    /// The faults the scenario injects.
    pub fn faults(&self) -> &FaultSpec {
        self.faults.spec()
    }

    /// The ground-truth instance image from `pose`: row-major `(v, u)`, 0 = table or background,
    /// otherwise the object id of [`Simulator::truth`]. For evaluation only.
    pub fn instances(&self, pose: &CameraPose) -> Vec<u16> {
        self.raster(pose).id
    }

    /// How many pixels of the image from `pose` show the target (ground truth). Renders only
    /// the window around the target's projection; inside it the result equals the full
    /// instance image's.
    pub fn target_pixels(&self, pose: &CameraPose) -> usize {
        let t = &self.objects[self.target];
        if !t.present {
            return 0;
        }
        target_pixels_among(
            &self.render_items(),
            t,
            &self.physics,
            &self.table_plane(),
            &self.intrinsics,
            pose,
        )
    }

    /// A frame and its instance image rendered from the same raster (for writing datasets).
    pub fn capture_with_instances(&mut self, pose: &CameraPose) -> (Observation, Vec<u16>) {
        let raster = self.raster(pose);
        let obs = self.observation_from(&raster, pose);
        (obs, raster.id)
    }

    /// The world-frame position (metres) of `o`'s tag where the item lies now; `None` when
    /// it carries none.
    fn tag_position(&self, o: &SimObject) -> Option<PointWorld> {
        let (_, local, _) = o.tag.as_ref()?;
        let p = self
            .physics
            .pose(o.body)
            .transform_point(convert::to_vec3(*local));
        Some(convert::to_point(p))
    }

    /// World-frame positions (metres) of the tags of items still in the scene, by object id.
    fn tag_positions(&self) -> Vec<(&Epc, PointWorld, &[f64])> {
        self.objects
            .iter()
            .filter(|o| o.present)
            .filter_map(|o| {
                let (epc, _, offsets) = o.tag.as_ref()?;
                if !self.faults.reads_tag(epc) {
                    return None;
                }
                Some((epc, self.tag_position(o)?, offsets.as_slice()))
            })
            .collect()
    }

    /// Time-of-flight range reads of every tag in the scene from the antenna positions
    /// (world frame, metres), by the core's [`ReaderModel`]; stop `i` is stamped at
    /// `i · time_per_stop_s` seconds. Tags of lifted items are no longer read.
    pub fn rfid_reads(
        &mut self,
        antennas_world: &[PointWorld],
        time_per_stop_s: f64,
    ) -> Vec<RfidRead> {
        let tags: Vec<(Epc, PointWorld)> = self
            .tag_positions()
            .into_iter()
            .map(|(e, p, _)| (e.clone(), p))
            .collect();
        let mut out = Vec::new();
        for (epc, p) in &tags {
            out.extend(self.reader.range_reads(
                epc,
                p,
                antennas_world,
                time_per_stop_s,
                &mut self.rfid_rng,
            ));
        }
        self.faults
            .corrupt_ranges(&mut out, self.reader.range.nlos_bias_m);
        out
    }

    /// Phase reads (wrapped, with each tag's unknown per-channel offset) of every tag in the
    /// scene, `channels_per_stop` hopping channels per antenna position.
    pub fn rfid_phase_reads(
        &mut self,
        antennas_world: &[PointWorld],
        channels_per_stop: usize,
        time_per_stop_s: f64,
    ) -> Vec<RfidRead> {
        let tags: Vec<(Epc, PointWorld, Vec<f64>)> = self
            .tag_positions()
            .into_iter()
            .map(|(e, p, o)| (e.clone(), p, o.to_vec()))
            .collect();
        let mut out = Vec::new();
        for (epc, p, offsets) in &tags {
            out.extend(self.reader.phase_reads(
                epc,
                p,
                antennas_world,
                channels_per_stop,
                offsets,
                time_per_stop_s,
                &mut self.rfid_rng,
            ));
        }
        out
    }

    /// Runs the square scan: frames at every stop and range reads along the antenna's path;
    /// the clock advances by the path at arm speed plus a dwell per stop. Frames lost to the
    /// `dropped_frames` fault are missing from the result; with the `moved_tags` fault, tagged
    /// items are disturbed after the scan (see [`FaultSpec::moved_tags`]). After
    /// [`Simulator::scanned`], the first call returns the scan made there.
    pub fn square_scan(&mut self) -> Result<ScanResult, SimError> {
        if let Some(done) = self.recorded_scan.take() {
            return Ok(*done);
        }
        let plan = self.scan_plan();
        if let Some(first) = plan.camera_poses.first() {
            self.clock.move_to(first.centre_world());
        }
        let mut observations = Vec::with_capacity(plan.camera_poses.len());
        let mut frames_dropped = 0;
        for p in &plan.camera_poses {
            // The frame is rendered either way, so that the sensor noise of the others does
            // not depend on which were lost.
            let obs = self.capture(p);
            if self.faults.drops_frame() {
                frames_dropped += 1;
            } else {
                observations.push(obs);
            }
        }
        let travel_s = plan.path_length_m / self.spec.timing.arm_speed_m_s;
        let per_stop = travel_s / plan.antenna_path.len().max(1) as f64;
        let reads = self.rfid_reads(&plan.antenna_path, per_stop);
        self.clock
            .wait(travel_s + self.spec.timing.scan_stop_s * plan.camera_poses.len() as f64);
        self.disturb_tagged_items()?;
        Ok(ScanResult {
            observations,
            reads,
            plan,
            frames_dropped,
        })
    }

    /// The `moved_tags` fault: each present tagged item, with the fault's probability, is moved
    /// and turned, dropped from 2 cm above the highest item, and the pile re-settles.
    fn disturb_tagged_items(&mut self) -> Result<(), SimError> {
        let mut moved = false;
        for i in 0..self.objects.len() {
            if !(self.objects[i].present && self.objects[i].tag.is_some()) {
                continue;
            }
            let Some((shift, yaw)) = self.faults.disturbance() else {
                continue;
            };
            let top = self
                .objects
                .iter()
                .filter(|o| o.present)
                .flat_map(|o| o.mesh.vertices_in(&self.physics.pose(o.body)))
                .map(|v| v.z)
                .fold(0.0f32, f32::max);
            let o = &self.objects[i];
            let pose = self.physics.pose(o.body);
            let low = o
                .mesh
                .vertices_in(&pose)
                .iter()
                .map(|v| v.z)
                .fold(f32::INFINITY, f32::min);
            // Stay over the table, 10 cm in from its edges.
            let half = self
                .spec
                .table
                .half_extent_m
                .map(|h| (h - 0.1).max(0.0) as f32);
            let t = pose.translation;
            let x = (t.x + shift[0] as f32).clamp(-half[0], half[0]);
            let y = (t.y + shift[1] as f32).clamp(-half[1], half[1]);
            let lift = top - low + 0.02;
            self.physics
                .nudge(o.body, Vec3::new(x - t.x, y - t.y, lift), yaw as f32);
            moved = true;
        }
        if moved {
            self.settle_present("re-settling after moving tagged items (fault)")?;
        }
        Ok(())
    }

    /// The catalog of tagged items (EPC → bounding-box sides), as a warehouse would know it.
    pub fn catalog(&self) -> Catalog {
        let mut c = Catalog::new();
        for o in &self.objects {
            if let Some((epc, _, _)) = &o.tag {
                c.insert(CatalogItem {
                    epc: epc.clone(),
                    dims: BoxDims::new(o.shape.bbox_sides_m()).expect("positive sides"),
                    name: Some(o.shape.kind_name().to_owned()),
                });
            }
        }
        c
    }

    /// What the robot is told to look for: the target's bounding box and, when tagged, its EPC.
    pub fn target_spec(&self) -> TargetSpec {
        let t = &self.objects[self.target];
        TargetSpec {
            dims: BoxDims::new(t.shape.bbox_sides_m()).expect("positive sides"),
            epc: t.tag.as_ref().map(|(e, _, _)| e.clone()),
        }
    }

    /// The `scan.toml` contents of this scenario (workspace, depth in millimetres, the target),
    /// with the workspace's default voxel edge of 0.025 m.
    pub fn scan_config(&self) -> ScanConfig {
        self.scan_config_at(DEFAULT_RESOLUTION)
            .expect("validated workspace at the default resolution")
    }

    /// [`Simulator::scan_config`] with voxels of `resolution_m` metres; an error when the
    /// workspace box cannot be gridded so (a resolution that is not positive, too many voxels).
    pub fn scan_config_at(&self, resolution_m: f64) -> Result<ScanConfig, SimError> {
        let s = &self.spec.scan;
        Ok(ScanConfig {
            workspace: GridSpec::from_bounds(s.workspace_min_m, s.workspace_max_m, resolution_m)?,
            depth_scale: 0.001,
            max_range: self.spec.camera.max_range_m,
            target: Some(self.target_spec()),
            raw: serde_json::Value::Null,
        })
    }

    /// Whether the target is still in the scene (it leaves when lifted).
    pub fn target_present(&self) -> bool {
        self.objects[self.target].present
    }

    /// The target's id (the value of its pixels in [`Simulator::instances`]; always 1).
    /// Ground truth: for evaluation and oracle code only.
    pub fn target_id(&self) -> u16 {
        self.objects[self.target].id
    }

    /// The surface vertices of item `id` in the world frame at its body's pose now, metres, in
    /// the physics' single precision; `None` for an id no item has. Ground truth: for
    /// evaluation and oracle code only.
    pub fn item_vertices_world(&self, id: u16) -> Option<Vec<[f32; 3]>> {
        let o = self.objects.iter().find(|o| o.id == id)?;
        let pose = self.physics.pose(o.body);
        Some(
            o.mesh
                .vertices_in(&pose)
                .into_iter()
                .map(|v| v.to_array())
                .collect(),
        )
    }

    /// The id of the item a vertical line at world `(x, y)` (metres) meets first coming down
    /// from above the scene; `None` when it meets only the table, a wall, or nothing. Ground
    /// truth: for evaluation and oracle code only.
    pub fn first_item_below(&self, x: f64, y: f64) -> Option<u16> {
        self.first_below(x, y)
            .filter(|(u, _)| *u != STATIC_USER_DATA)
            .map(|(u, _)| self.objects[u as usize].id)
    }

    /// The ground truth: object poses, which is the target, true tag positions. For evaluation
    /// and oracle code only; a policy must not see it.
    pub fn truth(&self) -> Truth {
        let objects = self
            .objects
            .iter()
            .map(|o| {
                let pose = o
                    .pose_when_removed
                    .unwrap_or_else(|| self.physics.pose(o.body));
                ObjectTruth {
                    id: o.id,
                    shape: o.shape.clone(),
                    pose: PoseTruth::from_glam(&pose),
                    bbox_sides_m: o.shape.bbox_sides_m(),
                    color_rgb: o.color,
                    pile: o.pile,
                    epc: o.tag.as_ref().map(|t| t.0.clone()),
                    present: o.present,
                }
            })
            .collect();
        let tags = self
            .objects
            .iter()
            .filter(|o| o.present)
            .zip(self.tag_positions_by_object())
            .filter_map(|(o, p)| {
                Some(TagTruth {
                    epc: o.tag.as_ref()?.0.clone(),
                    object_id: o.id,
                    position: p?,
                })
            })
            .collect();
        Truth {
            seed: self.spec.seed,
            draws: self.attempts,
            covers_laid: self.covers_laid,
            target_id: self.objects[self.target].id,
            objects,
            tags,
        }
    }

    fn tag_positions_by_object(&self) -> Vec<Option<[f64; 3]>> {
        self.objects
            .iter()
            .filter(|o| o.present)
            .map(|o| self.tag_position(o).map(|p| [p.x, p.y, p.z]))
            .collect()
    }

    /// Removes object `index` from the scene and re-settles the rest; items pushed off the
    /// table leave too.
    pub(crate) fn remove_and_settle(&mut self, index: usize) -> Result<usize, SimError> {
        let o = &mut self.objects[index];
        o.present = false;
        o.pose_when_removed = Some(self.physics.pose(o.body));
        self.physics.remove(o.body);
        self.settle_present("re-settling after a grasp")
    }

    /// Steps until every item still on the table sleeps, then drops those that left it.
    /// Returns the steps taken.
    pub(crate) fn settle_present(&mut self, stage: &'static str) -> Result<usize, SimError> {
        let bodies: Vec<_> = self
            .objects
            .iter()
            .filter(|o| o.present)
            .map(|o| o.body)
            .collect();
        let steps = self
            .physics
            .settle(&bodies, self.spec.physics.max_settle_steps, stage)?;
        remove_fallen(
            &mut self.physics,
            &mut self.objects,
            &self.spec.table.half_extent_m,
        );
        Ok(steps)
    }
}

/// The render items of the present objects and the tray walls (walls render as table, id 0).
pub(crate) fn render_items_of<'a>(
    objects: &'a [SimObject],
    physics: &Physics,
    walls: &'a [(LocalMesh, Pose3)],
) -> Vec<RenderItem<'a>> {
    objects
        .iter()
        .filter(|o| o.present)
        .map(|o| RenderItem {
            id: o.id,
            mesh: &o.mesh,
            pose_world: physics.pose(o.body),
        })
        .chain(walls.iter().map(|(mesh, pose)| RenderItem {
            id: 0,
            mesh,
            pose_world: *pose,
        }))
        .collect()
}

/// How many pixels of the image from `pose` show `target` among `items` (ground truth).
/// Renders only the window around the target's projection; inside it the result equals the
/// full instance image's.
pub(crate) fn target_pixels_among(
    items: &[RenderItem<'_>],
    target: &SimObject,
    physics: &Physics,
    table: &TablePlane,
    k: &Intrinsics,
    pose: &CameraPose,
) -> usize {
    let body = physics.pose(target.body);
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for v in &target.mesh.vertices {
        let w = body.transform_point(Vec3::from_array(*v));
        let c = pose.world_to_camera(&convert::to_point(w));
        let Some((u, v)) = k.project(&c) else {
            // Part of the target behind the camera: count on the whole image.
            return id_pixels_in_window(items, Some(table), k, pose, Window::whole(k), target.id);
        };
        lo = [lo[0].min(u), lo[1].min(v)];
        hi = [hi[0].max(u), hi[1].max(v)];
    }
    let u0 = lo[0].floor().max(0.0);
    let v0 = lo[1].floor().max(0.0);
    let u1 = hi[0].ceil().min((k.width - 1) as f64);
    let v1 = hi[1].ceil().min((k.height - 1) as f64);
    if u1 < u0 || v1 < v0 {
        return 0;
    }
    let window = Window {
        u0: u0 as usize,
        u1: u1 as usize,
        v0: v0 as usize,
        v1: v1 as usize,
    };
    id_pixels_in_window(items, Some(table), k, pose, window, target.id)
}

/// The tray walls and dressing pieces of a scenario as render meshes with `T_world_wall`.
fn wall_meshes(spec: &ScenarioSpec) -> Vec<(LocalMesh, Pose3)> {
    crate::physics::tray_walls(spec)
        .into_iter()
        .map(|(c, half)| {
            let shape = ItemShape::Box {
                half_m: convert::to_array(half),
            };
            (shape.local_mesh(), Pose3::from_translation(c))
        })
        .chain(
            spec.dressing
                .pieces(spec)
                .into_iter()
                .map(|p| (p.shape.local_mesh(), p.pose_world)),
        )
        .collect()
}

/// The rotation that rests an item on its largest face: its shortest bounding-box side
/// vertical (cylinders and capsules, axis local y, lie on their side).
pub(crate) fn resting_rotation(shape: &ItemShape) -> Quat {
    let sides = shape.bbox_sides_m();
    let shortest = (0..3)
        .min_by(|&a, &b| sides[a].total_cmp(&sides[b]))
        .unwrap_or(2);
    match (shape, shortest) {
        (ItemShape::Cylinder { .. } | ItemShape::Capsule { .. }, _) => Quat::IDENTITY,
        (_, 0) => Quat::from_rotation_y(PI / 2.0),
        (_, 1) => Quat::from_rotation_x(PI / 2.0),
        _ => Quat::IDENTITY,
    }
}

/// An item of [`Simulator::arranged`].
#[derive(Debug, Clone, PartialEq)]
pub struct ArrangedItem {
    /// Its shape (body frame).
    pub shape: ItemShape,
    /// Initial position of the body origin, world frame, metres.
    pub position_world: [f64; 3],
    /// Initial rotation about world z, radians.
    pub yaw_rad: f64,
    /// Whether it carries a tag.
    pub tagged: bool,
}

/// What [`Simulator::square_scan`] returns.
#[derive(Debug, Clone)]
pub struct ScanResult {
    /// One frame per camera stop.
    pub observations: Vec<Observation>,
    /// Range reads along the antenna's path.
    pub reads: Vec<RfidRead>,
    /// The plan that was followed.
    pub plan: ScanPlan,
    /// Frames lost to the `dropped_frames` fault (missing from `observations`).
    pub frames_dropped: usize,
}

/// Shapes that roll and get extra damping so they come to rest.
fn rolls(shape: &ItemShape) -> bool {
    matches!(
        shape,
        ItemShape::Ball { .. } | ItemShape::Capsule { .. } | ItemShape::Cylinder { .. }
    )
}

pub(crate) fn add_object(
    physics: &mut Physics,
    objects: &mut Vec<SimObject>,
    shape: ItemShape,
    mesh: LocalMesh,
    spawn: Spawn,
    color: [u8; 3],
    pile: usize,
) -> Result<(), SimError> {
    let collider = shape.collider().ok_or_else(|| SimError::Mesh {
        path: shape.kind_name().into(),
        reason: "degenerate convex hull".into(),
    })?;
    let damped = rolls(&shape);
    let index = objects.len();
    let (body, collider) = physics.add_body(collider, spawn, index as u128, damped);
    objects.push(SimObject {
        id: (index + 1) as u16,
        shape,
        mesh,
        body,
        collider,
        color,
        pile,
        tag: None,
        present: true,
        pose_when_removed: None,
    });
    Ok(())
}

/// The lowest z of `mesh`'s vertices under `rotation`, relative to its origin (metres; at
/// most 0).
fn lowest_z(mesh: &LocalMesh, rotation: Quat) -> f32 {
    mesh.vertices
        .iter()
        .map(|v| (rotation * Vec3::from_array(*v)).z)
        .fold(0.0, f32::min)
}

/// A tag for an item of `mesh`: a point on its surface (body frame, metres), a random EPC and
/// the reader's phase offsets for it, drawn from `rng` in that order.
fn draw_tag(
    mesh: &LocalMesh,
    reader: &ReaderModel,
    rng: &mut ChaCha8Rng,
) -> (Epc, [f64; 3], Vec<f64>) {
    let p = mesh.random_surface_point(rng);
    let epc = Epc(format!("E280{:020X}", rng.random::<u128>() >> 48));
    (epc, p, reader.draw_phase_offsets(rng))
}

/// Drops one item at `xy` (world frame, metres) with `rotation`, its lowest point 1 cm above
/// whatever lies under its drop point ([`spawn_floor`]), in a random distractor colour, into
/// `pile`; then steps the scene for the spec's steps between drops. Draws the colour from
/// `rng`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn drop_item(
    physics: &mut Physics,
    objects: &mut Vec<SimObject>,
    spec: &ScenarioSpec,
    shape: ItemShape,
    xy: [f32; 2],
    rotation: Quat,
    pile: usize,
    rng: &mut ChaCha8Rng,
) -> Result<(), SimError> {
    let mesh = shape.local_mesh();
    let top = spawn_floor(physics, objects, xy, bounding_radius(&mesh));
    let lowest = lowest_z(&mesh, rotation);
    let color = hsv_to_rgb(
        rng.random_range(45.0..315.0),
        rng.random_range(0.35..0.85),
        rng.random_range(0.45..0.95),
    );
    add_object(
        physics,
        objects,
        shape,
        mesh,
        Spawn {
            position: Vec3::new(xy[0], xy[1], top - lowest + 0.01),
            rotation,
        },
        color,
        pile,
    )?;
    for _ in 0..spec.physics.steps_between_drops {
        physics.step();
    }
    Ok(())
}

/// The highest vertex of any present item whose bounding circle (in xy) may overlap one of `radius`
/// dropped at `xy` (world frame, metres), or 0 for the bare table.
pub(crate) fn spawn_floor(
    physics: &Physics,
    objects: &[SimObject],
    xy: [f32; 2],
    radius: f32,
) -> f32 {
    let mut top = 0.0f32;
    for o in objects.iter().filter(|o| o.present) {
        let pose = physics.pose(o.body);
        let p = pose.translation;
        let r = bounding_radius(&o.mesh);
        let d = ((p.x - xy[0]).powi(2) + (p.y - xy[1]).powi(2)).sqrt();
        if d < r + radius {
            let highest = o
                .mesh
                .vertices
                .iter()
                .map(|v| pose.transform_point(Vec3::from_array(*v)).z)
                .fold(f32::MIN, f32::max);
            top = top.max(highest);
        }
    }
    top
}

/// Flat boxes (tissue packs, glove boxes) laid side by side across the target's footprint
/// when the scenario wants it hidden: each at most 7.5 cm wide so that the gripper can take it,
/// together spanning the footprint plus 2 cm. `fp_lo`/`fp_hi` is the footprint shrunk to half
/// (see [`footprint`]). Returns shapes and their drop points (world xy, metres).
fn cover_strips(
    fp_lo: [f32; 2],
    fp_hi: [f32; 2],
    rng: &mut ChaCha8Rng,
) -> Vec<(ItemShape, [f32; 2])> {
    let centre = [0.5 * (fp_lo[0] + fp_hi[0]), 0.5 * (fp_lo[1] + fp_hi[1])];
    let ext = [
        2.0 * (fp_hi[0] - fp_lo[0]) + 0.02,
        2.0 * (fp_hi[1] - fp_lo[1]) + 0.02,
    ];
    // Strips run along the footprint's shorter axis and are stacked along the longer one.
    let (long, short) = if ext[0] >= ext[1] { (0, 1) } else { (1, 0) };
    // Neighbouring strips overlap by about 2 cm (each later one lands on the previous edge).
    let n = (ext[long] / 0.055).ceil().max(1.0) as usize;
    let width = (ext[long] / n as f32 + 0.02).min(0.075) as f64;
    let length = ((ext[short] + 0.03) as f64).clamp(0.08, crate::scenario::MAX_ITEM_SIDE_M);
    (0..n)
        .map(|i| {
            let mut half = [0.0; 3];
            half[long] = width / 2.0;
            half[short] = length / 2.0;
            half[2] = rng.random_range(0.015..0.02);
            let mut xy = centre;
            xy[long] = centre[long] - 0.5 * ext[long] + (i as f32 + 0.5) * ext[long] / n as f32;
            (ItemShape::FlatBox { half_m: half }, xy)
        })
        .collect()
}

/// The world-frame xy box (metres) under an object, shrunk by a quarter on each side.
fn footprint(physics: &Physics, o: &SimObject) -> ([f32; 2], [f32; 2]) {
    let pose = physics.pose(o.body);
    let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
    for v in &o.mesh.vertices {
        let w = pose.transform_point(Vec3::from_array(*v));
        lo = [lo[0].min(w.x), lo[1].min(w.y)];
        hi = [hi[0].max(w.x), hi[1].max(w.y)];
    }
    let q = [(hi[0] - lo[0]) / 4.0, (hi[1] - lo[1]) / 4.0];
    ([lo[0] + q[0], lo[1] + q[1]], [hi[0] - q[0], hi[1] - q[1]])
}

fn remove_fallen(physics: &mut Physics, objects: &mut [SimObject], half: &[f64; 2]) {
    for o in objects.iter_mut().filter(|o| o.present) {
        let p = physics.pose(o.body).translation;
        if p.z < FALLEN_Z_M || p.x.abs() > half[0] as f32 || p.y.abs() > half[1] as f32 {
            o.present = false;
            o.pose_when_removed = Some(physics.pose(o.body));
            physics.remove(o.body);
        }
    }
}

fn pile_centres(spec: &ScenarioSpec, rng: &mut ChaCha8Rng) -> Result<Vec<[f32; 2]>, Draw> {
    let a = spec.table.pile_area_half_m;
    let sep = spec.table.pile_spacing_m;
    let mut centres: Vec<[f64; 2]> = Vec::new();
    for tries in 0..5000 {
        if centres.len() == spec.piles {
            break;
        }
        if tries % 50 == 49 {
            // A greedy start that leaves no room: start over.
            centres.clear();
        }
        let c = if spec.piles == 1 {
            [rng.random_range(-0.05..0.05), rng.random_range(-0.05..0.05)]
        } else {
            [rng.random_range(-a..a), rng.random_range(-a..a)]
        };
        if centres
            .iter()
            .all(|o| ((o[0] - c[0]).powi(2) + (o[1] - c[1]).powi(2)).sqrt() >= sep)
        {
            centres.push(c);
        }
    }
    if centres.len() < spec.piles {
        return Err(Draw::Fatal(SimError::Spec(crate::scenario::SpecError {
            field: "table.pile_spacing_m".into(),
            value: format!("{sep}"),
            reason: format!(
                "cannot place {} piles this far apart within ±{a} m (table.pile_area_half_m)",
                spec.piles
            ),
        })));
    }
    Ok(centres.iter().map(|c| [c[0] as f32, c[1] as f32]).collect())
}

/// Picks the tagged distractors (object indices) so that the nearest-tag category holds.
fn choose_tagged(
    spec: &ScenarioSpec,
    objects: &[SimObject],
    touching: &[usize],
    rng: &mut ChaCha8Rng,
) -> Result<Vec<usize>, Draw> {
    let present: Vec<usize> = (1..objects.len()).filter(|&i| objects[i].present).collect();
    let n = spec.tagged;
    let pick = |pool: Vec<usize>, k: usize, rng: &mut ChaCha8Rng| -> Option<Vec<usize>> {
        if pool.len() < k {
            return None;
        }
        let mut pool = pool;
        for i in 0..k {
            let j = rng.random_range(i..pool.len());
            pool.swap(i, j);
        }
        pool.truncate(k);
        Some(pool)
    };
    let target_pile = objects[0].pile;
    let chosen = match spec.nearest_tag {
        NearestTag::Any => pick(present.clone(), n, rng),
        NearestTag::Touching => pick(touching.to_vec(), 1, rng).and_then(|first| {
            let rest: Vec<usize> = present.iter().copied().filter(|i| *i != first[0]).collect();
            pick(rest, n - 1, rng).map(|mut r| {
                r.insert(0, first[0]);
                r
            })
        }),
        NearestTag::SamePile => {
            let far: Vec<usize> = present
                .iter()
                .copied()
                .filter(|i| !touching.contains(i))
                .collect();
            let same: Vec<usize> = far
                .iter()
                .copied()
                .filter(|&i| objects[i].pile == target_pile)
                .collect();
            pick(same, 1, rng).and_then(|first| {
                let rest: Vec<usize> = far.iter().copied().filter(|i| *i != first[0]).collect();
                pick(rest, n - 1, rng).map(|mut r| {
                    r.insert(0, first[0]);
                    r
                })
            })
        }
        NearestTag::OtherPiles => pick(
            present
                .iter()
                .copied()
                .filter(|&i| objects[i].pile != target_pile && !touching.contains(&i))
                .collect(),
            n,
            rng,
        ),
    };
    let mut chosen = chosen.ok_or_else(|| {
        Draw::Reject(format!(
            "cannot tag {n} items with nearest tag {:?} ({} touch the target)",
            spec.nearest_tag,
            touching.len()
        ))
    })?;
    chosen.sort_unstable();
    Ok(chosen)
}
