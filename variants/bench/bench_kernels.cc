// Google Benchmark microbenchmarks of every kernel of every registered
// variant, linking the same library as the driver (build/float/libsph.a):
// rebinning, sorting, density, acceleration and the integrator+walls step,
// on a dam-break state and on a random cloud, over n from 1e3 to 1e6.
//
// Every benchmark reports items per second (particles), SetComplexityN(n),
// and the rates of pair candidates (distances computed) and pair
// interactions (pair terms evaluated) as counted by the kernels themselves,
// so ns per candidate and per interaction follow from one run. Threaded
// variants take the thread count as an argument and use real time.
#include <benchmark/benchmark.h>

#include <climits>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <omp.h>

extern "C" {
#include "core/bins.h"
#include "core/effects.h"
#include "core/init.h"
#include "core/integrate.h"
#include "core/variant.h"
}

namespace {

// An all-pairs variant (cost exponent 2) checks 5e9 pairs in one density
// call at n = 1e5: its benchmarks stop at this n.
constexpr long kAllPairsMaxN = 10000;
const std::vector<long> kSizes = {1000, 10000, 100000, 1000000};
const std::vector<long> kThreads = {1, 2};

enum class Scene { dam_break, random_cloud };
const char *scene_name(Scene scene) { return scene == Scene::dam_break ? "dam_break" : "random_cloud"; }

// h for about n particles: the fill spacing h/1.3 over the fluid's area.
double h_for(Scene scene, long n)
{
    const double area = scene == Scene::dam_break ? 0.25 : 1.0;
    return 1.3 * std::sqrt(area / static_cast<double>(n));
}

[[noreturn]] void out_of_memory(const sph_variant *variant, long n)
{
    std::fprintf(stderr, "sph-bench: out of memory creating the %s workspace for n = %ld\n", variant->name, n);
    std::exit(1);
}

struct StateDeleter {
    void operator()(sph_state *s) const { sph_state_free(s); }
};
using StatePtr = std::unique_ptr<sph_state, StateDeleter>;

// The dam break at about n particles (dt scaled with h, as in the sweeps), or
// n particles uniform in the unit square with walls off, mass normalised.
StatePtr make_state(Scene scene, long n)
{
    const sph_params params = sph_params_at_h(sph_default_params(), h_for(scene, n));
    StatePtr s;
    if (scene == Scene::dam_break) {
        sph_region box = sph_reference_dam_break();
        size_t count = 0;
        s.reset(sph_fill_regions(&box, 1, 1.3, params, SPH_REFERENCE_EFFECTS, &count));
    } else {
        s.reset(sph_state_create(static_cast<size_t>(n), params, SPH_PRESSURE | SPH_VISCOSITY));
        std::mt19937_64 random(12345);
        std::uniform_real_distribution<double> unit(0.0, 1.0);
        std::normal_distribution<double> speed(0.0, 0.1);
        for (long i = 0; i < n; ++i) {
            s->particles[i].x = static_cast<real>(unit(random));
            s->particles[i].y = static_cast<real>(unit(random));
            s->particles[i].vx = static_cast<real>(speed(random));
            s->particles[i].vy = static_cast<real>(speed(random));
        }
    }
    // One serial density pass: a sorting variant sorts once, whatever the schedule.
    const sph_variant *normaliser = sph_variant_for_setup();
    const sph_run_config config = {1, LLONG_MAX, SPH_DEFAULT_SKIN};
    int ok = 1;
    void *workspace = sph_variant_create(normaliser, s.get(), &config, &ok);
    if (!ok)
        out_of_memory(normaliser, n);
    sph_normalize_mass(s.get(), normaliser, workspace);
    sph_variant_destroy(normaliser, workspace);
    return s;
}

// Built once per (scene, n) and copied for every benchmark run.
const sph_state &base_state(Scene scene, long n)
{
    static std::map<std::pair<int, long>, StatePtr> cache;
    auto &slot = cache[{static_cast<int>(scene), n}];
    if (!slot)
        slot = make_state(scene, n);
    return *slot;
}

StatePtr copy_state(const sph_state &base)
{
    StatePtr s(sph_state_create(base.n, base.params, base.effects));
    std::memcpy(s->particles, base.particles, base.n * sizeof *base.particles);
    s->mass = base.mass;
    return s;
}

enum class Kernel { rebin, sort, density, accel, integrate };
const char *kernel_name(Kernel kernel)
{
    switch (kernel) {
    case Kernel::rebin: return "rebin";
    case Kernel::sort: return "sort";
    case Kernel::density: return "density";
    case Kernel::accel: return "accel";
    case Kernel::integrate: return "integrate";
    }
    return "?";
}

// A variant's own state and workspace, brought to where `kernel` starts:
// binned (prepare), with densities (for the acceleration), with accelerations
// (for the integrator).
// The prepare kernel rebins only: the sort benchmark sorts explicitly.
struct Setup {
    StatePtr state;
    void *workspace = nullptr;
    const sph_variant *variant;
    sph_run_config config;
    Setup(const sph_variant *v, Scene scene, long n, int threads)
        : state(copy_state(base_state(scene, n))), variant(v), config{threads, LLONG_MAX, SPH_DEFAULT_SKIN}
    {
        omp_set_num_threads(threads);
        int ok = 1;
        workspace = sph_variant_create(v, state.get(), &config, &ok);
        if (!ok)
            out_of_memory(v, n);
        sph_compute_forces(v, state.get(), workspace);
    }
    ~Setup() { sph_variant_destroy(variant, workspace); }
};

void run_kernel(Kernel kernel, Setup &setup)
{
    sph_state *s = setup.state.get();
    const sph_variant *v = setup.variant;
    switch (kernel) {
    case Kernel::rebin:
        v->prepare(s, setup.workspace);
        break;
    case Kernel::sort:
        // The counting sort, and the rebin that must follow it.
        sph_cell_sort(s, setup.workspace);
        break;
    case Kernel::density:
        v->density(s, setup.workspace);
        break;
    case Kernel::accel:
        v->accel(s, setup.workspace);
        break;
    case Kernel::integrate: {
        // The leapfrog with the walls and the check it fuses; a verdict
        // other than stable would show in the particles, which the
        // benchmark does not read.
        uint32_t failed_particle;
        benchmark::DoNotOptimize(
            sph_leapfrog_step(s, sph_variant_integrates_in_parallel(v, &setup.config), &failed_particle));
        break;
    }
    }
}

void bench_kernel(benchmark::State &state, const sph_variant *variant, Kernel kernel, Scene scene)
{
    const long n_target = state.range(0);
    const int threads = static_cast<int>(state.range(1));
    Setup setup(variant, scene, n_target, threads);
    sph_state *s = setup.state.get();
    const sph_pair_counts before = s->pairs;
    for (auto _ : state) {
        run_kernel(kernel, setup);
        benchmark::ClobberMemory();
    }
    const double candidates = static_cast<double>(s->pairs.candidates - before.candidates);
    const double interactions = static_cast<double>(s->pairs.interactions - before.interactions);
    const long n = static_cast<long>(s->n);
    state.SetComplexityN(n);
    state.SetItemsProcessed(state.iterations() * n);
    state.counters["n"] = benchmark::Counter(static_cast<double>(n));
    state.counters["pair_candidates"] = benchmark::Counter(candidates, benchmark::Counter::kIsRate);
    state.counters["pair_interactions"] = benchmark::Counter(interactions, benchmark::Counter::kIsRate);
    // Per call, so that ns per candidate follows from the real time alone.
    state.counters["candidates_per_call"] = benchmark::Counter(candidates, benchmark::Counter::kAvgIterations);
    state.counters["interactions_per_call"] = benchmark::Counter(interactions, benchmark::Counter::kAvgIterations);
}

void register_all()
{
    for (size_t index = 0; index < sph_variant_count(); ++index) {
        const sph_variant *variant = sph_variant_at(index);
        for (Kernel kernel : {Kernel::rebin, Kernel::sort, Kernel::density, Kernel::accel, Kernel::integrate}) {
            if (kernel == Kernel::rebin && !variant->prepare)
                continue;
            if (kernel == Kernel::sort && !variant->sorted_cells)
                continue;
            for (Scene scene : {Scene::dam_break, Scene::random_cloud}) {
                const std::string name =
                    std::string(kernel_name(kernel)) + "/" + variant->name + "/" + scene_name(scene);
                auto *bench = benchmark::RegisterBenchmark(name.c_str(), bench_kernel, variant, kernel, scene);
                bench->ArgNames({"n", "threads"})->UseRealTime()->Unit(benchmark::kMicrosecond);
                bench->Complexity(benchmark::oAuto);
                for (long n : kSizes) {
                    if (variant->cost_exponent > 1 && n > kAllPairsMaxN)
                        continue;
                    if (variant->parallel) {
                        for (long threads : kThreads)
                            bench->Args({n, threads});
                    } else {
                        bench->Args({n, 1});
                    }
                }
            }
        }
    }
}

} // namespace

#ifndef SPH_COMPILER
#define SPH_COMPILER "unknown"
#define SPH_CFLAGS "unknown"
#endif
#ifndef SPH_BENCH_COMPILER
#define SPH_BENCH_COMPILER "unknown"
#define SPH_BENCH_FLAGS "unknown"
#endif

int main(int argc, char **argv)
{
    // The build, in the JSON context: the library's (the timed code) and this file's.
    benchmark::AddCustomContext("sph_compiler", SPH_COMPILER);
    benchmark::AddCustomContext("sph_flags", SPH_CFLAGS);
    benchmark::AddCustomContext("sph_bench_compiler", SPH_BENCH_COMPILER);
    benchmark::AddCustomContext("sph_bench_flags", SPH_BENCH_FLAGS);
    register_all();
    benchmark::Initialize(&argc, argv);
    if (benchmark::ReportUnrecognizedArguments(argc, argv))
        return 1;
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
