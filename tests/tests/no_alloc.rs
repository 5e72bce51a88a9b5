//! `World::step` allocates nothing after warm-up: stepping the cholecystectomy scene
//! (springs, implicit dashpots, every constraint kind, broad and narrow phase, a
//! moving grasper holding tissue; with each solver variant) and a scene with a
//! kinematic node makes no heap allocation at all. Over the cholecystectomy's whole
//! script, every frame that allocates is one whose contact buffers grew
//! (`System::contact_capacity`), and the grasp and the release allocate nothing.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: every call is forwarded unchanged to the system allocator; the counter has
// no effect on the memory handed out.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn count(f: impl FnOnce()) -> usize {
    ALLOCS.store(0, Ordering::Relaxed);
    COUNTING.store(true, Ordering::Relaxed);
    f();
    COUNTING.store(false, Ordering::Relaxed);
    ALLOCS.load(Ordering::Relaxed)
}

#[test]
fn stepping_allocates_nothing() {
    use viscera::experiments::{cube_material, cube_scene};
    use viscera::glam::Vec3;
    use viscera::scenes::DefaultScene;
    use viscera::SolverSettings;

    let frame = |scene: &mut DefaultScene| {
        let t = scene.world.time() + 1.0 / 60.0;
        scene.drive(t);
        scene.world.step();
    };

    // The whole script, frame by frame (the tool pose set and the step): a frame
    // that allocates is one in which the contact buffers grew past any earlier
    // frame's, and the frames of the grasp and of the release allocate nothing.
    let mut scene = DefaultScene::new();
    let (mut most, mut events, mut growing) = (0, 0, Vec::new());
    for f in 1..=scene.frames {
        let was = scene.world.tools()[0].grasping;
        let n = count(|| frame(&mut scene));
        let capacity = scene.world.system().contact_capacity();
        let grew = capacity > most;
        most = most.max(capacity);
        if was != scene.world.tools()[0].grasping {
            events += 1;
            assert_eq!(n, 0, "frame {f}: the grasp or release allocated {n} times");
        }
        assert!(
            n == 0 || grew,
            "frame {f}: {n} allocations, and the contact buffers did not grow"
        );
        if n > 0 {
            growing.push((f, n));
        }
    }
    assert_eq!(events, 2, "the script grasps once and releases once");
    println!("cholecystectomy script: frames that allocated (frame, count), each with its contact buffers grown: {growing:?}");

    // The cholecystectomy: warm up through the grasp, then count over frames of the
    // drag, with contacts, the grasp and the membrane active.
    let mut scene = DefaultScene::new();
    for _ in 0..130 {
        frame(&mut scene);
    }
    let mut split = 0;
    let n = count(|| {
        for _ in 0..40 {
            frame(&mut scene);
            if scene.world.last_substeps() > scene.world.settings().substeps {
                split += 1;
            }
        }
    });
    assert!(scene.world.tools()[0].grasping, "counted while grasping");
    assert_eq!(n, 0, "default scene: {n} allocations in 40 frames");
    assert!(
        split > 0,
        "the counted frames include frames split by adaptive substepping"
    );
    println!("default scene: 0 allocations in 40 frames, {split} of them split");

    // The same with the other solver variants, whose Jacobi passes are planned and
    // their scratch grown in the first frame: counted over the rest phase (frames 20
    // to 59: contacts active, no grasp events, which allocate; at these settings a
    // Jacobi sweep holds the fundus too loosely for the grasp to take hold later).
    // The liver's Jacobi strain-limit pass is long enough to run on the rayon pool,
    // and a parallel call from outside a pool queues its jobs in rayon's global
    // injector, which allocates a block per few dozen jobs: so these frames are
    // stepped inside a pool, where the jobs go to the workers' own deques.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("pool");
    for solver in [viscera::Solver::Jacobi, viscera::Solver::Hybrid] {
        let mut scene = DefaultScene::new();
        let mut st = *scene.world.settings();
        st.solver = solver;
        scene.world.set_settings(st).expect("valid");
        let n = pool.install(|| {
            for _ in 0..20 {
                frame(&mut scene);
            }
            count(|| {
                for _ in 0..40 {
                    frame(&mut scene);
                }
            })
        });
        assert_eq!(
            n, 0,
            "default scene, {solver:?}: {n} allocations in 40 frames"
        );
    }

    let (mut cube, test) = cube_scene(&cube_material(1.0), SolverSettings::default(), true);
    cube.step();
    let x0 = cube.positions()[test.0 as usize];
    let n = count(|| {
        for k in 0..20 {
            cube.set_kinematic_target(test, x0 - Vec3::Z * (k as f32 * 1e-4))
                .expect("kinematic");
            cube.step();
        }
    });
    assert_eq!(
        n, 0,
        "cube with a kinematic node: {n} allocations in 20 frames"
    );
}
