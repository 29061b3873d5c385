// The machine's two roofs for the roofline (docs/roofline.md), as Google
// Benchmark benchmarks in bin/sph-bench beside the kernel benchmarks:
//
//   triad/double/threads:T        a[i] = b[i] + s c[i] over three arrays of
//                                 doubles far beyond the last-level cache
//                                 (STREAM's triad), on 1 and on all threads;
//   triad_l2/double/threads:T     the same within the caches: three arrays
//   triad_l3/double/threads:T     filling half of each thread's L2, or half
//                                 of the L3 (and more than the L2s hold), the
//                                 bandwidth roofs of a working set that fits
//                                 there (issue 39);
//   peak_fma/PRECISION/threads:T  independent chains x = fma(x, a, b), the
//                                 machine's vector FMA peak;
//   peak_scalar/float/threads:T   the same chains as scalar multiplies and
//                                 adds, the ceiling of code like the variants'
//                                 pair loops (scalar, and no FMA contraction in
//                                 the library's ISO C mode);
//   peak_sqrt/PRECISION/threads:T independent scalar chains x = sqrt(x), and
//   peak_div/PRECISION/threads:T  x = a / x: the throughput of the two
//                                 operations the pair terms pay most for
//                                 (the distance's sqrt, 1/rho and 1/r), which
//                                 a roof from the kernel's instruction mix
//                                 needs (issue 22);
//   peak_vsqrt/PRECISION/threads:T the same as vector chains, as many lanes
//   peak_vdiv/PRECISION/threads:T as peak_fma's: the vectorised pair loops'
//                                 (gather, verlet, cluster) square root and
//                                 divide throughput per lane.
//
// Bytes: bytes_per_second (SetBytesProcessed) counts the DRAM traffic of the
// triad, 4 arrays x elements x 8 bytes per call: b and c read, a written back
// and, as the store misses the cache, first read for ownership
// (write-allocate; the loop uses ordinary stores). The STREAM convention,
// which does not count the write-allocate read, is the counter
// stream_bytes_per_second, 3/4 of it.
// Flops: the counter flops (a rate, flops per second of real time): 2 per
// FMA, 1 per multiply or add, 1 per square root or divide.
// Threads are OpenMP threads inside one benchmark (real time), as for the
// parallel variants' kernels.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include <omp.h>
#include <unistd.h>

namespace {

// Three arrays of at least 2^24 doubles (128 MiB each), and together at least
// 8 times the last-level cache, capped at 2^27 (1 GiB) each.
long triad_elements()
{
    long last_level = 0;
#ifdef _SC_LEVEL3_CACHE_SIZE
    last_level = std::max(last_level, sysconf(_SC_LEVEL3_CACHE_SIZE));
#endif
    for (const auto &cache : benchmark::CPUInfo::Get().caches)
        last_level = std::max(last_level, static_cast<long>(cache.size));
    long elements = 1L << 24;
    while (elements < (1L << 27) && 3 * elements * static_cast<long>(sizeof(double)) < 8 * last_level)
        elements *= 2;
    return elements;
}

// The size in bytes of the cache of `level` (data or unified) Google
// Benchmark reads from the system, and how many CPUs share one; 0 where it
// lists none.
struct CacheSize {
    long bytes = 0;
    long sharing = 1;
};

CacheSize cache_of(int level)
{
    CacheSize found;
    for (const auto &cache : benchmark::CPUInfo::Get().caches)
        if (cache.level == level && cache.type != "Instruction") {
            found.bytes = static_cast<long>(cache.size);
            found.sharing = std::max(1, cache.num_sharing);
        }
    return found;
}

// Elements per array of a triad whose three arrays fill half of `bytes`,
// in whole 64-byte lines (8 doubles), at least one line each.
long elements_within(long bytes)
{
    const long elements = bytes / 2 / 3 / static_cast<long>(sizeof(double));
    return std::max(8L, elements / 8 * 8);
}

struct FreeDeleter {
    void operator()(double *p) const { std::free(p); }
};
using Array = std::unique_ptr<double[], FreeDeleter>;

Array allocate(long elements)
{
    void *memory = nullptr;
    if (posix_memalign(&memory, 64, static_cast<size_t>(elements) * sizeof(double)) != 0) {
        std::fprintf(stderr, "sph-bench: out of memory for the triad arrays (%ld doubles)\n", elements);
        std::exit(1);
    }
    return Array(static_cast<double *>(memory));
}

// Allocated once and first touched by the loop's own static schedule on all
// threads (pages land where the threads run on a NUMA machine).
struct TriadArrays {
    long n;
    Array a, b, c;
    TriadArrays() : n(triad_elements()), a(allocate(n)), b(allocate(n)), c(allocate(n))
    {
        double *pa = a.get(), *pb = b.get(), *pc = c.get();
#pragma omp parallel for schedule(static) num_threads(omp_get_num_procs())
        for (long i = 0; i < n; ++i) {
            pa[i] = 0.0;
            pb[i] = 1.0;
            pc[i] = 2.0;
        }
    }
};

TriadArrays &triad_arrays()
{
    static TriadArrays arrays;
    return arrays;
}

// The cache triads' arrays, `elements` each, allocated and first touched by
// the calling thread (they are small; each run's threads then load their
// chunks into their own caches in the untimed first call).
struct CacheTriad {
    long n;
    Array a, b, c;
    explicit CacheTriad(long elements) : n(elements), a(allocate(n)), b(allocate(n)), c(allocate(n))
    {
        for (long i = 0; i < n; ++i) {
            a[i] = 0.0;
            b[i] = 1.0;
            c[i] = 2.0;
        }
    }
};

// `rounds` triads over [0, n) in one parallel region: each thread's static
// chunk is the same every round, so it stays in that thread's caches, and no
// round waits for another thread (nowait). The barrier stops the compiler
// from merging the rounds (each stores what the last stored).
__attribute__((noinline)) void triad_rounds(double *__restrict a, const double *__restrict b,
                                            const double *__restrict c, double s, long n, int threads,
                                            long rounds)
{
#pragma omp parallel num_threads(threads)
    for (long round = 0; round < rounds; ++round) {
#pragma omp for schedule(static) nowait
        for (long i = 0; i < n; ++i)
            a[i] = b[i] + s * c[i];
        asm volatile("" ::: "memory");
    }
}

// The triad within a cache level: level 2 sizes the arrays to half of one
// L2 per thread (private L2s: the threads' chunks each in their own),
// level 3 to half of the L3, and at least twice what the threads' L2s hold.
// The same byte count as the DRAM triad (4 arrays, the write-allocate read
// counted), so that one byte model meets every roof.
void bench_cache_triad(benchmark::State &state, int level)
{
    const int threads = static_cast<int>(state.range(0));
    const CacheSize l2 = cache_of(2), l3 = cache_of(3);
    const CacheSize cache = level == 2 ? l2 : l3;
    if (cache.bytes <= 0) {
        state.SkipWithError("the system lists no cache of this level");
        return;
    }
    long bytes = level == 2 ? cache.bytes * threads / l2.sharing : cache.bytes;
    if (level == 3)
        bytes = std::max(bytes, 4 * l2.bytes * threads / l2.sharing);
    CacheTriad arrays(elements_within(bytes));
    const long n = arrays.n;
    // About 0.5 ms of work per call at the L2's bandwidth, whatever the size.
    const long rounds = std::max(1L, (1L << 22) / n);
    triad_rounds(arrays.a.get(), arrays.b.get(), arrays.c.get(), 3.0, n, threads, rounds);
    for (auto _ : state) {
        triad_rounds(arrays.a.get(), arrays.b.get(), arrays.c.get(), 3.0, n, threads, rounds);
        benchmark::ClobberMemory();
    }
    const double element = static_cast<double>(sizeof(double));
    const double calls = static_cast<double>(state.iterations()) * static_cast<double>(rounds);
    state.SetBytesProcessed(static_cast<int64_t>(calls * 4.0 * static_cast<double>(n) * element));
    state.counters["stream_bytes_per_second"] =
        benchmark::Counter(calls * 3.0 * static_cast<double>(n) * element, benchmark::Counter::kIsRate);
    state.counters["n"] = benchmark::Counter(static_cast<double>(n));
    state.counters["bytes_per_call"] = benchmark::Counter(4.0 * static_cast<double>(n) * element);
    state.counters["working_set_bytes"] = benchmark::Counter(3.0 * static_cast<double>(n) * element);
    if (arrays.a[n / 2] != 1.0 + 3.0 * 2.0)
        state.SkipWithError("triad: wrong result");
}

__attribute__((noinline)) void triad(double *__restrict a, const double *__restrict b,
                                     const double *__restrict c, double s, long n, int threads)
{
#pragma omp parallel for schedule(static) num_threads(threads)
    for (long i = 0; i < n; ++i)
        a[i] = b[i] + s * c[i];
}

void bench_triad(benchmark::State &state)
{
    const int threads = static_cast<int>(state.range(0));
    TriadArrays &arrays = triad_arrays();
    const long n = arrays.n;
    for (auto _ : state) {
        triad(arrays.a.get(), arrays.b.get(), arrays.c.get(), 3.0, n, threads);
        benchmark::ClobberMemory();
    }
    const double element = static_cast<double>(sizeof(double));
    state.SetBytesProcessed(state.iterations() * 4 * n * static_cast<long>(sizeof(double)));
    state.counters["stream_bytes_per_second"] =
        benchmark::Counter(static_cast<double>(state.iterations()) * 3 * n * element, benchmark::Counter::kIsRate);
    state.counters["n"] = benchmark::Counter(static_cast<double>(n));
    state.counters["bytes_per_call"] = benchmark::Counter(4 * n * element);
    if (arrays.a[n / 2] != 1.0 + 3.0 * 2.0)
        state.SkipWithError("triad: wrong result");
}

// The vector registers of the build's target: 32 of 64 bytes with AVX-512
// (Intel Xeon since Skylake-SP, AMD Zen 4), 16 of 32 bytes with AVX2 (AMD
// Zen 1-3, older Intel), 16 of 16 bytes with SSE only.
#if defined(__AVX512F__)
constexpr int kVectorBytes = 64, kVectorRegisters = 32;
#elif defined(__AVX__)
constexpr int kVectorBytes = 32, kVectorRegisters = 16;
#else
constexpr int kVectorBytes = 16, kVectorRegisters = 16;
#endif
// Independent vector chains: at least the FMA latency times the FMA ports (4
// x 2 = 8 on current x86 cores), at most 24, and every one in a register with
// a, b and two spare registers beside them: 24 with AVX-512, 12 with AVX2.
// More chains than registers spill to the stack and measure the loads and
// stores instead (24 chains of 64 bytes on AVX2 are 48 ymm registers of 16:
// 53.6 GFLOP/s float on one AMD EPYC core, where 12 chains give 98.2;
// docs/roofline.md).
constexpr int kVectorChains = std::min(24, kVectorRegisters - 4);
template <typename T>
constexpr int kLanes = kVectorChains * kVectorBytes / static_cast<int>(sizeof(T));
// Rounds per call: the same flops per call on every target (10^6 rounds of
// 24 chains of 64 bytes).
constexpr long kPeakRepeats = 1000000L * 24 * 64 / (kVectorChains * kVectorBytes);
// Scalar chains: enough for the two scalar multiply/add ports' latency.
constexpr int kScalarChains = 16;

// x = fma(x, a, b) on kLanes independent chains. prefer-vector-width=512
// lets the vectoriser use the full AVX-512 width where there is one
// (-march=native prefers 256 bits; without AVX-512 it changes nothing); the
// unroll pragma keeps every chain in a register.
template <typename T>
__attribute__((noinline, target("prefer-vector-width=512"))) T fma_chains(long repeats, T a, T b)
{
    T x[kLanes<T>];
    for (int k = 0; k < kLanes<T>; ++k)
        x[k] = static_cast<T>(k) * static_cast<T>(1e-3);
    for (long r = 0; r < repeats; ++r) {
#pragma GCC unroll 64
        for (int k = 0; k < kLanes<T>; ++k)
            x[k] = std::fma(x[k], a, b);
    }
    T sum = 0;
    for (int k = 0; k < kLanes<T>; ++k)
        sum += x[k];
    return sum;
}

// The same recurrence as a multiply and an add (no contraction in ISO mode),
// kept scalar.
template <typename T>
__attribute__((noinline, optimize("no-tree-vectorize", "no-tree-slp-vectorize", "fp-contract=off")))
T scalar_chains(long repeats, T a, T b)
{
    T x[kScalarChains];
    for (int k = 0; k < kScalarChains; ++k)
        x[k] = static_cast<T>(k) * static_cast<T>(1e-3);
    for (long r = 0; r < repeats; ++r) {
#pragma GCC unroll 64
        for (int k = 0; k < kScalarChains; ++k)
            x[k] = x[k] * a + b;
    }
    T sum = 0;
    for (int k = 0; k < kScalarChains; ++k)
        sum += x[k];
    return sum;
}

// x = sqrt(x) or x = a / x on kScalarChains independent chains, scalar: the
// chains hide the operation's latency, so a call measures its throughput.
// sqrt's chains tend to 1 and a / x's alternate between x and a / x: no
// overflow and no subnormals. -fno-math-errno (CXXFLAGS_BENCH, as the library
// is built) keeps sqrt one instruction: with errno, every sqrt also tests its
// argument and branches to libm's sqrt for a negative one.
template <typename T, bool kDivide>
__attribute__((noipa, optimize("no-tree-vectorize", "no-tree-slp-vectorize"))) T root_or_divide_chains(long repeats,
                                                                                                    T a)
{
    T x[kScalarChains];
    for (int k = 0; k < kScalarChains; ++k)
        x[k] = static_cast<T>(2 + k);
    for (long r = 0; r < repeats; ++r) {
#pragma GCC unroll 64
        for (int k = 0; k < kScalarChains; ++k)
            x[k] = kDivide ? a / x[k] : std::sqrt(x[k]);
    }
    T sum = 0;
    for (int k = 0; k < kScalarChains; ++k)
        sum += x[k];
    return sum;
}

// The same recurrences on kLanes<T> chains, vectorised (one vsqrtps/vdivps
// or their double and 512-bit forms per vector of chains). noipa keeps a
// unknown inside: with a propagated as a constant, GCC found the chains
// whose x = a / (a / x) returns to x exactly and left two thirds of the
// vectors out of the round loop, so the rate read 2-3 times the machine's
// (tests/test_roofline.py counts the divides in the loop).
template <typename T, bool kDivide>
__attribute__((noipa, target("prefer-vector-width=512"))) T vector_root_or_divide_chains(long repeats, T a)
{
    T x[kLanes<T>];
    for (int k = 0; k < kLanes<T>; ++k)
        x[k] = static_cast<T>(2 + k);
    for (long r = 0; r < repeats; ++r) {
#pragma GCC unroll 64
        for (int k = 0; k < kLanes<T>; ++k)
            x[k] = kDivide ? a / x[k] : std::sqrt(x[k]);
    }
    T sum = 0;
    for (int k = 0; k < kLanes<T>; ++k)
        sum += x[k];
    return sum;
}

enum class Peak { fma, scalar, sqrt, divide, vector_sqrt, vector_divide };

// One call: kPeakRepeats rounds of every vector chain (10^6 of the scalar
// ones) on each of `threads` threads, a few milliseconds (7-10 ms on one
// 2 GHz AVX-512 core, 8 ms on a 3 GHz AVX2 EPYC core), so that starting and
// joining the threads is a small part of a call.
// a < 1 and b > 0 keep x near b / (1 - a): no overflow, no subnormals.
template <typename T>
void bench_peak(benchmark::State &state, Peak kind)
{
    const int threads = static_cast<int>(state.range(0));
    // The slow operations take 10^5 rounds (scalar) or 10^5 / 4 (vector), a
    // few milliseconds as the others'.
    const bool vector = kind == Peak::fma || kind == Peak::vector_sqrt || kind == Peak::vector_divide;
    const bool slow = kind != Peak::fma && kind != Peak::scalar;
    const long repeats = kind == Peak::fma ? kPeakRepeats : !slow ? 1000000 : vector ? 25000 : 100000;
    const int lanes = vector ? kLanes<T> : kScalarChains;
    // One FMA, or one multiply and one add; one square root or divide.
    const double flops_per_lane = slow ? 1.0 : 2.0;
    std::vector<T> sums(static_cast<size_t>(threads));
    const T a = static_cast<T>(0.999999), b = static_cast<T>(1e-6);
    for (auto _ : state) {
#pragma omp parallel num_threads(threads)
        {
            const int me = omp_get_thread_num();
            T sum = 0;
            switch (kind) {
            case Peak::fma:
                sum = fma_chains<T>(repeats, a, b);
                break;
            case Peak::scalar:
                sum = scalar_chains<T>(repeats, a, b);
                break;
            case Peak::sqrt:
                sum = root_or_divide_chains<T, false>(repeats, a);
                break;
            case Peak::divide:
                sum = root_or_divide_chains<T, true>(repeats, a);
                break;
            case Peak::vector_sqrt:
                sum = vector_root_or_divide_chains<T, false>(repeats, a);
                break;
            case Peak::vector_divide:
                sum = vector_root_or_divide_chains<T, true>(repeats, a);
                break;
            }
            sums[static_cast<size_t>(me)] = sum;
        }
        benchmark::DoNotOptimize(sums.data());
        benchmark::ClobberMemory();
    }
    const double per_call = flops_per_lane * lanes * static_cast<double>(repeats) * threads;
    state.counters["flops"] = benchmark::Counter(per_call * static_cast<double>(state.iterations()),
                                                 benchmark::Counter::kIsRate);
    state.counters["flops_per_call"] = benchmark::Counter(per_call);
    state.counters["n"] = benchmark::Counter(static_cast<double>(lanes));
    if (!std::isfinite(static_cast<double>(sums[0])))
        state.SkipWithError("peak: non-finite chains");
}

std::vector<long> thread_counts()
{
    const long all = std::max(1, omp_get_num_procs());
    return all > 1 ? std::vector<long>{1, all} : std::vector<long>{1};
}

benchmark::internal::Benchmark *apply_threads(benchmark::internal::Benchmark *bench)
{
    bench->ArgNames({"threads"});
    for (long threads : thread_counts())
        bench->Arg(threads);
    return bench->UseRealTime()->Unit(benchmark::kMillisecond);
}

// The peaks are compute-bound and steady: 0.05 s per repetition (this
// overrides --benchmark_min_time) keeps all of these benchmarks to a few
// seconds under make bench's 5 repetitions.
constexpr double kPeakMinTime = 0.05;

// Registered at static initialisation, before bench_kernels.cc's main
// registers the kernel benchmarks.
const bool registered = [] {
    apply_threads(benchmark::RegisterBenchmark("triad/double", bench_triad));
    apply_threads(benchmark::RegisterBenchmark("triad_l2/double", bench_cache_triad, 2))->MinTime(kPeakMinTime);
    apply_threads(benchmark::RegisterBenchmark("triad_l3/double", bench_cache_triad, 3))->MinTime(kPeakMinTime);
    // Each peak at both precisions (peak_scalar in float only: the variants' pair loops).
    const struct {
        const char *family;
        Peak kind;
        bool float_only;
    } peaks[] = {{"peak_fma", Peak::fma, false},          {"peak_scalar", Peak::scalar, true},
                 {"peak_sqrt", Peak::sqrt, false},        {"peak_div", Peak::divide, false},
                 {"peak_vsqrt", Peak::vector_sqrt, false}, {"peak_vdiv", Peak::vector_divide, false}};
    for (const auto &peak : peaks) {
        const std::string family = peak.family;
        apply_threads(benchmark::RegisterBenchmark((family + "/float").c_str(), bench_peak<float>, peak.kind))
            ->MinTime(kPeakMinTime);
        if (!peak.float_only)
            apply_threads(benchmark::RegisterBenchmark((family + "/double").c_str(), bench_peak<double>, peak.kind))
                ->MinTime(kPeakMinTime);
    }
    return true;
}();

} // namespace
