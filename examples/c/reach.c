/* A 2-D reach task planned by curio from C.
 *
 * A point starts at the origin of the square [-1, 1]^2 and must come within 0.2 of the target
 * (0.75, 0.5). An action is two floats; each coordinate moves by 0.25 times the action clamped to
 * [-1, 1]. A move that would leave the square is infeasible.
 *
 * The program plans with the defaults (RND curiosity, PPO policy, the paper's profile), prints
 * the plan, then replays the plan's actions through its own world and checks that they reach the
 * goal. Usage: reach [seed]. Exit status 0 when solved and checked.
 *
 * Build (see README "Use from C/C++"):
 *   cc -I adapters/ffi/include examples/c/reach.c target/debug/libcurio_ffi.a \
 *      -lgcc_s -lutil -lrt -lpthread -lm -ldl -lc
 */
#include <curio.h>

#include <stdio.h>
#include <stdlib.h>

typedef struct {
    float x, y;
} point;

typedef struct {
    float target_x, target_y, radius, step;
    unsigned long expansions; /* counts callbacks: user data is the world's own */
} reach_world;

static float clampf(float v, float lo, float hi) { return v < lo ? lo : (v > hi ? hi : v); }

static int32_t observe(void *user, const void *state, float *obs) {
    (void)user;
    const point *p = state;
    obs[0] = p->x;
    obs[1] = p->y;
    return 0;
}

/* The child arrives as a copy of the parent; the seed is unused (the world is deterministic). */
static int32_t expand(void *user, const void *state, const float *action, uint64_t seed, void *child) {
    (void)seed;
    reach_world *w = user;
    const point *p = state;
    point *c = child;
    w->expansions++;
    float x = p->x + w->step * clampf(action[0], -1.0f, 1.0f);
    float y = p->y + w->step * clampf(action[1], -1.0f, 1.0f);
    if (x < -1.0f || x > 1.0f || y < -1.0f || y > 1.0f) return CURIO_EXPAND_INFEASIBLE;
    c->x = x;
    c->y = y;
    return CURIO_EXPAND_CHILD;
}

static int32_t is_goal(void *user, const void *state) {
    const reach_world *w = user;
    const point *p = state;
    float dx = p->x - w->target_x, dy = p->y - w->target_y;
    return dx * dx + dy * dy < w->radius * w->radius;
}

int main(int argc, char **argv) {
    reach_world rw = {0.75f, 0.5f, 0.2f, 0.25f, 0};
    curio_world world = {
        .user = &rw,
        .state_size = sizeof(point),
        .obs_dim = 2,
        .action_dim = 2,
        .flags = 0,
        .observe = observe,
        .expand = expand,
        .is_goal = is_goal,
    };
    curio_config config;
    curio_config_default(&config);
    config.seed = argc > 1 ? strtoull(argv[1], NULL, 10) : 7;

    char err[256];
    curio_planner *planner = NULL;
    point start = {0.0f, 0.0f};
    if (curio_planner_new_world(&world, &start, &config, &planner, err, sizeof err) != CURIO_OK) {
        fprintf(stderr, "curio_planner_new_world: %s\n", err);
        return 1;
    }

    curio_solve_info info;
    curio_status st = curio_planner_solve(planner, 20000, 0.0, &info, err, sizeof err);
    if (st != CURIO_OK) {
        fprintf(stderr, "curio_planner_solve: %s\n", err);
        curio_planner_free(planner);
        return 1;
    }
    if (info.outcome != CURIO_OUTCOME_SOLVED) {
        printf("exhausted after %llu samples\n", (unsigned long long)info.samples);
        curio_planner_free(planner);
        return 2;
    }

    /* Replay the plan's raw actions through the world itself: the last state must be a goal. */
    point at = start;
    for (size_t i = 0; i < info.plan_len; i++) {
        float action[2];
        point reached, next = at;
        size_t n = 0;
        if (curio_planner_plan_action(planner, i, action, 2, &n, err, sizeof err) != CURIO_OK ||
            curio_planner_plan_state(planner, i, &reached, sizeof reached, &n, err, sizeof err) != CURIO_OK) {
            fprintf(stderr, "plan step %zu: %s\n", i, err);
            curio_planner_free(planner);
            return 1;
        }
        if (expand(&rw, &at, action, 0, &next) != CURIO_EXPAND_CHILD || next.x != reached.x || next.y != reached.y) {
            fprintf(stderr, "plan step %zu does not replay\n", i);
            curio_planner_free(planner);
            return 1;
        }
        printf("step %zu: action (%.6f, %.6f) -> (%.6f, %.6f)\n", i, action[0], action[1], reached.x, reached.y);
        at = next;
    }
    int ok = is_goal(&rw, &at) == 1;
    printf("%s: %zu steps, %llu samples, %zu nodes\n", ok ? "solved" : "NOT A GOAL", info.plan_len,
           (unsigned long long)info.samples, info.nodes);
    curio_planner_free(planner);
    return ok ? 0 : 1;
}
