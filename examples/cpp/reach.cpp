// The 2-D reach task of examples/c/reach.c, from C++: the world is a class, the planner handle a
// std::unique_ptr with curio_planner_free as its deleter, and every status becomes an exception.
//
// Build: c++ -std=c++17 -I adapters/ffi/include examples/cpp/reach.cpp
//            target/debug/libcurio_ffi.a -lgcc_s -lutil -lrt -lpthread -lm -ldl -lc
#include <curio.h>

#include <algorithm>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

struct Point {
    float x, y;
};

class Reach {
  public:
    // Each callback gets the world back through `user`.
    curio_world table() {
        curio_world w{};
        w.user = this;
        w.state_size = sizeof(Point);
        w.obs_dim = 2;
        w.action_dim = 2;
        w.flags = 0;
        w.observe = [](void *, const void *s, float *obs) -> int32_t {
            const Point *p = static_cast<const Point *>(s);
            obs[0] = p->x;
            obs[1] = p->y;
            return 0;
        };
        w.expand = [](void *user, const void *s, const float *a, uint64_t, void *c) -> int32_t {
            return static_cast<Reach *>(user)->step(*static_cast<const Point *>(s), a, static_cast<Point *>(c));
        };
        w.is_goal = [](void *user, const void *s) -> int32_t {
            return static_cast<Reach *>(user)->goal(*static_cast<const Point *>(s)) ? 1 : 0;
        };
        return w;
    }

    int32_t step(const Point &p, const float *a, Point *child) const {
        Point n{p.x + 0.25f * std::clamp(a[0], -1.0f, 1.0f), p.y + 0.25f * std::clamp(a[1], -1.0f, 1.0f)};
        if (n.x < -1 || n.x > 1 || n.y < -1 || n.y > 1) return CURIO_EXPAND_INFEASIBLE;
        *child = n;
        return CURIO_EXPAND_CHILD;
    }

    bool goal(const Point &p) const {
        float dx = p.x - 0.75f, dy = p.y - 0.5f;
        return dx * dx + dy * dy < 0.04f;
    }
};

void check(curio_status st, const char *err) {
    if (st != CURIO_OK) throw std::runtime_error(std::string(err) + " (status " + std::to_string(st) + ")");
}

using PlannerPtr = std::unique_ptr<curio_planner, decltype(&curio_planner_free)>;

}  // namespace

int main() {
    try {
        Reach reach;
        curio_world world = reach.table();
        curio_config config;
        check(curio_config_default(&config), "");
        config.seed = 11;
        char err[256] = "";
        Point start{0, 0};
        curio_planner *raw = nullptr;
        check(curio_planner_new_world(&world, &start, &config, &raw, err, sizeof err), err);
        PlannerPtr planner(raw, &curio_planner_free);

        curio_solve_info info{};
        check(curio_planner_solve(planner.get(), 20000, 0.0, &info, err, sizeof err), err);
        if (info.outcome != CURIO_OUTCOME_SOLVED) throw std::runtime_error("exhausted");

        Point at = start;
        for (size_t i = 0; i < info.plan_len; i++) {
            size_t n = 0;
            check(curio_planner_plan_action(planner.get(), i, nullptr, 0, &n, err, sizeof err), err);  // size query
            std::vector<float> action(n);
            check(curio_planner_plan_action(planner.get(), i, action.data(), action.size(), &n, err, sizeof err), err);
            Point next = at;
            if (reach.step(at, action.data(), &next) != CURIO_EXPAND_CHILD) throw std::runtime_error("plan does not replay");
            at = next;
        }
        if (!reach.goal(at)) throw std::runtime_error("plan does not reach the goal");
        std::printf("solved: %zu steps, %llu samples\n", info.plan_len, static_cast<unsigned long long>(info.samples));
        return 0;
    } catch (const std::exception &e) {
        std::fprintf(stderr, "reach: %s\n", e.what());
        return 1;
    }
}
