/*
 * drive.c: a C program that uses viscera through its C API, compiled, linked against
 * libviscera_capi.a and run by capi/tests/c_program.rs.
 *
 * 1. Builds a cantilever of tets from C arrays (0.1 m x 0.02 m x 0.02 m, 5 cells of
 *    six tets), pins its x = 0 face, steps it 2 s under gravity and checks that the
 *    free end sagged by a plausible amount, reading positions both through the
 *    zero-copy view and by copy.
 * 2. Builds the default cholecystectomy scene, replays the grasper's script with
 *    viscera_world_set_tool_pose for 2 s (it grasps the fundus at 1.7 s) and reads
 *    the force on the grasper.
 * 3. Loads the scene file argv[1] (scenes/beam.toml), plays half its frames with
 *    viscera_world_advance, and checks that the malformed scene file argv[2] gives
 *    VISC_FILE_ERROR with a located message.
 * 4. Checks error handling: NULL pointers, an out-of-range tet index, a node that
 *    is not kinematic, a tool that does not exist.
 * 5. Builds the same beam of the "liver" tissue preset (moduli in Pa, a Prony
 *    series) with viscera_builder_add_solid_tissue, steps it 2 s, and checks that a
 *    bad tissue is refused with a message naming the field.
 *
 * Prints one line per result; exits 0 when every check passed.
 */
#include "viscera.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define CHECK(call)                                                                    \
    do {                                                                               \
        ViscStatus check_status_ = (call);                                             \
        if (check_status_ != VISC_OK) {                                                \
            fprintf(stderr, "%s:%d: %s returned %s: %s\n", __FILE__, __LINE__, #call,  \
                    viscera_status_name((int32_t)check_status_),                       \
                    viscera_last_error_message());                                     \
            return 1;                                                                  \
        }                                                                              \
    } while (0)

#define EXPECT(cond, what)                                                             \
    do {                                                                               \
        if (!(cond)) {                                                                 \
            fprintf(stderr, "%s:%d: check failed: %s (%s)\n", __FILE__, __LINE__,      \
                    what, #cond);                                                      \
            return 1;                                                                  \
        }                                                                              \
    } while (0)

/* The beam: NX cells of CELL metres along x, one cell across y and z. */
#define NX 5
#define CELL 0.02f
#define NODES ((NX + 1) * 2 * 2)
#define TETS (NX * 6)
#define FRAMES 120
#define MAX_STRETCH 0.5 /* the material's strain limit: 50 % */

static uint32_t node_index(int i, int j, int k) { return (uint32_t)(i + (NX + 1) * (j + 2 * k)); }

/* The six Kuhn tets of a cube: corners by bits (x = 1, y = 2, z = 4), each a walk
 * from corner 0 to corner 7 along the three axes in one order. */
static const int KUHN[6][4] = {
    {0, 1, 3, 7}, {0, 1, 5, 7}, {0, 2, 3, 7}, {0, 2, 6, 7}, {0, 4, 5, 7}, {0, 4, 6, 7},
};

static double signed_volume6(const float *p, const uint32_t *t) {
    double a[3], b[3], c[3];
    for (int d = 0; d < 3; d++) {
        a[d] = (double)p[3 * t[1] + d] - p[3 * t[0] + d];
        b[d] = (double)p[3 * t[2] + d] - p[3 * t[0] + d];
        c[d] = (double)p[3 * t[3] + d] - p[3 * t[0] + d];
    }
    return a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) +
           a[2] * (b[0] * c[1] - b[1] * c[0]);
}

static void make_beam(float *positions, uint32_t *tets) {
    for (int k = 0; k < 2; k++)
        for (int j = 0; j < 2; j++)
            for (int i = 0; i <= NX; i++) {
                float *p = positions + 3 * node_index(i, j, k);
                p[0] = (float)i * CELL;
                p[1] = (float)j * CELL;
                p[2] = (float)k * CELL;
            }
    for (int i = 0; i < NX; i++)
        for (int t = 0; t < 6; t++) {
            uint32_t *tet = tets + 4 * (6 * i + t);
            for (int v = 0; v < 4; v++) {
                int c = KUHN[t][v];
                tet[v] = node_index(i + (c & 1), (c >> 1) & 1, (c >> 2) & 1);
            }
            if (signed_volume6(positions, tet) < 0) { /* positive orientation */
                uint32_t s = tet[1];
                tet[1] = tet[2];
                tet[2] = s;
            }
        }
}

static int beam(void) {
    float positions[3 * NODES];
    uint32_t tets[4 * TETS];
    make_beam(positions, tets);

    ViscBuilder *b = NULL;
    CHECK(viscera_builder_new(&b));
    ViscMaterial liver;
    CHECK(viscera_material_preset("liver", &liver));
    uint32_t body = 99;
    CHECK(viscera_builder_add_solid(b, "beam", positions, NODES, tets, TETS, &liver, &body));
    EXPECT(body == 0, "first body is body 0");
    uint32_t pinned[4] = {node_index(0, 0, 0), node_index(0, 1, 0), node_index(0, 0, 1),
                          node_index(0, 1, 1)};
    CHECK(viscera_builder_pin(b, body, pinned, 4));
    ViscSettings settings;
    CHECK(viscera_settings_default(&settings));
    EXPECT(settings.substeps == 8 && settings.gravity[2] < -9.8f, "default settings");
    CHECK(viscera_builder_set_settings(b, &settings));
    ViscWorld *w = NULL;
    CHECK(viscera_builder_build(b, &w));
    viscera_builder_free(b); /* the world does not need the builder */

    size_t n = 0;
    CHECK(viscera_world_node_count(w, &n));
    EXPECT(n == NODES, "node count");
    uint32_t first = 99, count = 0, tip = 0;
    CHECK(viscera_world_body_nodes(w, 0, &first, &count));
    EXPECT(first == 0 && count == NODES, "body 0 holds every node");
    CHECK(viscera_world_body_node(w, 0, node_index(NX, 1, 1), &tip));

    CHECK(viscera_world_step_n(w, FRAMES));
    double time = 0;
    CHECK(viscera_world_time(w, &time));
    /* FRAMES frames of the float frame length, summed in double. */
    EXPECT(fabs(time - FRAMES * (double)settings.frame_dt) < 1e-12, "simulated time");

    /* Zero-copy view and copy hold the same floats. */
    const float *view = NULL;
    size_t len = 0;
    CHECK(viscera_world_positions(w, &view, &len));
    EXPECT(view != NULL && len == 3 * NODES, "positions view");
    float copy[3 * NODES];
    CHECK(viscera_world_copy_positions(w, copy, 3 * NODES));
    EXPECT(memcmp(view, copy, sizeof copy) == 0, "view equals copy");
    const float *vview = NULL;
    size_t vlen = 0;
    float vcopy[3 * NODES];
    CHECK(viscera_world_velocities(w, &vview, &vlen));
    CHECK(viscera_world_copy_velocities(w, vcopy, 3 * NODES));
    EXPECT(vlen == 3 * NODES && memcmp(vview, vcopy, sizeof vcopy) == 0, "velocities");

    /* The pinned face did not move at all. */
    for (int p = 0; p < 4; p++)
        for (int d = 0; d < 3; d++)
            EXPECT(copy[3 * pinned[p] + d] == positions[3 * pinned[p] + d], "pinned nodes stay");

    /* The free end sagged: at least 1 mm, and no further than the beam can reach from
     * its pinned face with every edge at its 50 % stretch limit. */
    double drop = 0, reach = 0;
    for (int k = 0; k < 2; k++)
        for (int j = 0; j < 2; j++) {
            uint32_t e = node_index(NX, j, k);
            drop += (positions[3 * e + 2] - copy[3 * e + 2]) / 4.0;
        }
    reach = (1.0 + MAX_STRETCH) * NX * CELL;
    EXPECT(drop > 1e-3, "the free end sagged");
    for (int p = 0; p < 4; p++) {
        uint32_t e = node_index(NX, p & 1, p >> 1), s = pinned[p];
        double d2 = 0;
        for (int d = 0; d < 3; d++) d2 += pow((double)copy[3 * e + d] - copy[3 * s + d], 2);
        EXPECT(sqrt(d2) < reach, "the free end stays within reach of its support");
    }
    for (int p = 0; p < NODES; p++) EXPECT(isfinite(copy[3 * p + 2]), "finite positions");
    double ratio = 0;
    CHECK(viscera_world_volume_ratio(w, 0, &ratio));
    EXPECT(ratio > 0.9 && ratio < 1.1, "volume kept within 10 %");
    uint64_t faults = 1;
    CHECK(viscera_world_fault_count(w, &faults));
    EXPECT(faults == 0, "no faults");
    printf("beam: nodes=%u tets=%d frames=%d drop=%.4f m reach=%.3f m volume_ratio=%.4f\n",
           (unsigned)n, TETS, FRAMES, drop, reach, ratio);
    printf("beam: tip_z=%.9g\n", copy[3 * tip + 2]);

    /* Error handling on a live world. */
    EXPECT(viscera_world_positions(w, NULL, &len) == VISC_NULL_POINTER, "NULL out_ptr");
    EXPECT(strstr(viscera_last_error_message(), "out_ptr is NULL") != NULL, "message names it");
    float target[3] = {0, 0, 0};
    EXPECT(viscera_world_set_kinematic_target(w, tip, target) == VISC_WRONG_STATE,
           "tip is not kinematic");
    printf("error: %s\n", viscera_last_error_message());
    float small[3];
    EXPECT(viscera_world_copy_positions(w, small, 3) == VISC_OUT_OF_RANGE, "small buffer");
    printf("error: %s\n", viscera_last_error_message());

    viscera_world_free(w);
    return 0;
}

static int default_scene(void) {
    ViscWorld *w = NULL;
    CHECK(viscera_world_default_scene(&w));
    uint32_t tools = 0, bodies = 0;
    size_t n = 0;
    CHECK(viscera_world_tool_count(w, &tools));
    CHECK(viscera_world_body_count(w, &bodies));
    CHECK(viscera_world_node_count(w, &n));
    EXPECT(tools == 1 && bodies == 3, "liver, gallbladder, grasper");
    printf("scene: nodes=%u bodies=%u tools=%u\n", (unsigned)n, bodies, tools);

    /* Before anything touches it, the grasper feels nothing. */
    float force[3] = {1, 1, 1}, torque[3] = {1, 1, 1};
    CHECK(viscera_world_tool_force(w, 0, force, torque));
    EXPECT(force[0] == 0 && force[1] == 0 && force[2] == 0, "no force before contact");

    /* Replay the script to t = 2 s: up onto the fundus, close (grasp at 1.7 s), drag. */
    ViscPose pose;
    for (int frame = 1; frame <= FRAMES; frame++) {
        CHECK(viscera_world_scripted_pose(w, frame / 60.0, &pose));
        CHECK(viscera_world_set_tool_pose(w, 0, &pose));
        CHECK(viscera_world_step(w));
    }
    uint32_t grasping = 0;
    CHECK(viscera_world_tool_grasping(w, 0, &grasping));
    EXPECT(grasping == 1, "the grasper holds the fundus");
    CHECK(viscera_world_tool_force(w, 0, force, torque));
    double f = sqrt((double)force[0] * force[0] + (double)force[1] * force[1] +
                    (double)force[2] * force[2]);
    /* The pull of a grasped gallbladder: well above zero, far below what a hand
     * applies in surgery (tens of newtons). */
    EXPECT(f > 1e-3 && f < 20.0, "plausible grasp force");
    uint64_t faults = 1;
    CHECK(viscera_world_fault_count(w, &faults));
    EXPECT(faults == 0, "no faults");
    printf("scene: grasping=%u force_magnitude=%.4f N\n", grasping, f);
    printf("scene: force=%.9g %.9g %.9g torque=%.9g %.9g %.9g\n", force[0], force[1], force[2],
           torque[0], torque[1], torque[2]);

    EXPECT(viscera_world_tool_force(w, 3, force, torque) == VISC_OUT_OF_RANGE, "no tool 3");
    printf("error: %s\n", viscera_last_error_message());
    viscera_world_free(w);
    return 0;
}

static int scene_file(const char *path, const char *bad_path) {
    ViscWorld *w = NULL;
    CHECK(viscera_world_from_scene_file(path, &w));
    size_t frames = 0, n = 0;
    CHECK(viscera_world_scene_frames(w, &frames));
    CHECK(viscera_world_node_count(w, &n));
    EXPECT(frames == 120 && n == 650, "beam.toml: 120 frames, 650 nodes");
    const float *x = NULL;
    size_t len = 0;
    CHECK(viscera_world_positions(w, &x, &len));
    float start_z = x[len - 1];
    for (size_t f = 0; f < frames / 2; f++) CHECK(viscera_world_advance(w));
    CHECK(viscera_world_positions(w, &x, &len)); /* fetched again after stepping */
    EXPECT(len == 3 * n, "positions view");
    float end_z = x[len - 1];
    EXPECT(end_z < start_z - 1e-3f, "the free end sagged");
    uint64_t faults = 1;
    CHECK(viscera_world_fault_count(w, &faults));
    EXPECT(faults == 0, "no faults");
    /* Bodies and drives by name. */
    uint32_t body = 9, drives = 9, drive = 9;
    CHECK(viscera_world_find_body(w, "beam", &body));
    EXPECT(body == 0, "the beam is body 0");
    EXPECT(viscera_world_find_body(w, "liver", &body) == VISC_OUT_OF_RANGE, "no liver");
    printf("error: %s\n", viscera_last_error_message());
    CHECK(viscera_world_drive_count(w, &drives));
    EXPECT(drives == 0, "beam.toml has no drives");
    EXPECT(viscera_world_find_drive(w, "probe", &drive) == VISC_OUT_OF_RANGE, "no probe");
    printf("error: %s\n", viscera_last_error_message());
    printf("scene_file: nodes=%u frames=%u played=%u\n", (unsigned)n, (unsigned)frames,
           (unsigned)(frames / 2));
    printf("scene_file: last_z=%.9g\n", end_z);
    viscera_world_free(w);

    /* A malformed file: no world, and a message that says where. */
    w = NULL;
    EXPECT(viscera_world_from_scene_file(bad_path, &w) == VISC_FILE_ERROR, "malformed file");
    EXPECT(w == NULL, "no world on failure");
    printf("error: %s\n", viscera_last_error_message());
    EXPECT(viscera_world_from_scene_file(NULL, &w) == VISC_NULL_POINTER, "NULL path");
    EXPECT(strcmp(viscera_last_error_message(), "path is NULL") == 0, "message");
    return 0;
}

static int errors(void) {
    ViscMaterial m;
    CHECK(viscera_material_default(&m));
    float positions[3 * NODES];
    uint32_t tets[4 * TETS];
    make_beam(positions, tets);
    uint32_t body = 0;

    /* A NULL builder. */
    ViscStatus s = viscera_builder_add_solid(NULL, "beam", positions, NODES, tets, TETS, &m, &body);
    EXPECT(s == VISC_NULL_POINTER, "NULL builder");
    EXPECT(strcmp(viscera_last_error_message(), "builder is NULL") == 0, "message");
    printf("error: %s\n", viscera_last_error_message());

    /* An unknown preset. */
    EXPECT(viscera_material_preset("kidney", &m) == VISC_INVALID_ARGUMENT, "unknown preset");
    printf("error: %s\n", viscera_last_error_message());

    /* Tet 3 names node 99 of a 24-node body: the build fails and says so. */
    ViscBuilder *b = NULL;
    CHECK(viscera_builder_new(&b));
    tets[4 * 3 + 2] = 99;
    CHECK(viscera_builder_add_solid(b, "beam", positions, NODES, tets, TETS, &m, &body));
    ViscWorld *w = NULL;
    s = viscera_builder_build(b, &w);
    EXPECT(s == VISC_BUILD_FAILED, "out-of-range tet index");
    EXPECT(w == NULL, "no world on failure");
    EXPECT(strstr(viscera_last_error_message(), "tet 3 refers to node 99") != NULL,
           "message names the tet");
    char buf[256];
    size_t full = viscera_last_error(buf, sizeof buf);
    EXPECT(full == strlen(buf), "copied message");
    printf("error: %s\n", buf);
    char tiny[5];
    EXPECT(viscera_last_error(tiny, sizeof tiny) == full && strlen(tiny) == 4, "truncation");
    viscera_builder_free(b);
    viscera_builder_free(NULL); /* ignored */
    viscera_world_free(NULL);   /* ignored */
    return 0;
}

static int tissue_beam(void) {
    float positions[3 * NODES];
    uint32_t tets[4 * TETS];
    make_beam(positions, tets);
    ViscTissue liver;
    CHECK(viscera_tissue_preset("liver", &liver));
    EXPECT(liver.elasticity == VISC_ELASTICITY_MOONEY_RIVLIN && liver.n_prony == 2,
           "the liver tissue: Mooney-Rivlin with two Prony terms");

    /* A bad tissue: refused when added, the field named, no body added. */
    ViscBuilder *b = NULL;
    CHECK(viscera_builder_new(&b));
    uint32_t body = 99;
    ViscTissue bad = liver;
    bad.n_prony = VISC_MAX_PRONY + 1;
    EXPECT(viscera_builder_add_solid_tissue(b, "beam", positions, NODES, tets, TETS, &bad,
                                            &body) == VISC_INVALID_ARGUMENT,
           "too many Prony terms");
    printf("error: %s\n", viscera_last_error_message());
    bad = liver;
    bad.prony_tau[1] = -1.0f;
    EXPECT(viscera_builder_add_solid_tissue(b, "beam", positions, NODES, tets, TETS, &bad,
                                            &body) == VISC_INVALID_ARGUMENT,
           "a negative relaxation time");
    printf("error: %s\n", viscera_last_error_message());
    EXPECT(body == 99, "nothing written on failure");

    CHECK(viscera_builder_add_solid_tissue(b, "beam", positions, NODES, tets, TETS, &liver,
                                           &body));
    EXPECT(body == 0, "the first body added is body 0");
    uint32_t pinned[4] = {node_index(0, 0, 0), node_index(0, 1, 0), node_index(0, 0, 1),
                          node_index(0, 1, 1)};
    CHECK(viscera_builder_pin(b, body, pinned, 4));
    ViscWorld *w = NULL;
    CHECK(viscera_builder_build(b, &w));
    viscera_builder_free(b);
    CHECK(viscera_world_step_n(w, FRAMES));
    uint32_t tip = 0;
    CHECK(viscera_world_body_node(w, 0, node_index(NX, 1, 1), &tip));
    float copy[3 * NODES];
    CHECK(viscera_world_copy_positions(w, copy, 3 * NODES));
    EXPECT(copy[3 * tip + 2] < positions[3 * tip + 2] - 1e-3f, "the tissue beam sagged");
    uint64_t faults = 1;
    CHECK(viscera_world_fault_count(w, &faults));
    EXPECT(faults == 0, "no faults");
    printf("tissue: tip_z=%.9g\n", copy[3 * tip + 2]);
    viscera_world_free(w);
    return 0;
}

int main(int argc, char **argv) {
    if (argc != 3) {
        fprintf(stderr, "usage: drive SCENE_FILE MALFORMED_SCENE_FILE\n");
        return 2;
    }
    printf("viscera %s, C ABI %u\n", viscera_version(), viscera_abi_version());
    if (viscera_abi_version() != VISCERA_ABI_VERSION) {
        fprintf(stderr, "header and library disagree on the ABI version\n");
        return 1;
    }
    if (beam() != 0) return 1;
    if (default_scene() != 0) return 1;
    if (scene_file(argv[1], argv[2]) != 0) return 1;
    if (errors() != 0) return 1;
    if (tissue_beam() != 0) return 1;
    printf("drive.c: all checks passed\n");
    return 0;
}
