#include "pipeline/core/shard.h"

#include <cstdlib>
#include <stdexcept>

#include "pipeline/core/error.h"

namespace cpsim {

Shard Shard::Parse(const std::string& text, const std::string& source) {
  const auto slash = text.find('/');
  Shard s;
  try {
    if (slash == std::string::npos) throw std::invalid_argument("no slash");
    size_t used = 0;
    s.index = std::stoi(text.substr(0, slash), &used);
    if (used != slash) throw std::invalid_argument("index");
    const std::string n = text.substr(slash + 1);
    s.count = std::stoi(n, &used);
    if (used != n.size()) throw std::invalid_argument("count");
  } catch (const std::exception&) {
    throw InputError(source, "", "a shard I/N (for example 0/4) or auto, got '" + text + "'");
  }
  if (s.count < 1 || s.count > kMaxShards || s.index < 0 || s.index >= s.count) {
    throw InputError(source, "",
                     "a shard I/N with 0 <= I < N <= " + std::to_string(kMaxShards) + ", got '" + text + "'");
  }
  return s;
}

EnvLookup ProcessEnvironment() {
  return [](const std::string& name) -> std::optional<std::string> {
    const char* v = std::getenv(name.c_str());
    if (v == nullptr) return std::nullopt;
    return std::string(v);
  };
}

namespace {

constexpr long long kMaxEnvValue = 1000000000;  // far above any scheduler's array limit

// A variable holding a decimal integer in [0, kMaxEnvValue].
long long EnvInt(const EnvLookup& env, const std::string& name, const std::string& why) {
  const std::optional<std::string> v = env(name);
  if (!v) throw InputError(name, "", "set (" + why + "), but it is not");
  if (v->empty() || v->size() > 10 || v->find_first_not_of("0123456789") != std::string::npos ||
      std::stoll(*v) > kMaxEnvValue) {
    throw InputError(name, "", "a non-negative integer, got '" + *v + "'");
  }
  return std::stoll(*v);
}

std::string Assign(const std::string& name, long long value) { return name + "=" + std::to_string(value); }

ResolvedShard Checked(long long index, long long count, const std::string& count_source, std::string origin) {
  if (count < 1 || count > kMaxShards) {
    throw InputError(
        count_source, "",
        "a shard count in [1, " + std::to_string(kMaxShards) + "], got " + std::to_string(count));
  }
  if (index >= count) {
    throw InputError(count_source, "",
                     "more shards than the shard index " + std::to_string(index) + " (" + origin + ")");
  }
  return {Shard{static_cast<int>(index), static_cast<int>(count)}, std::move(origin)};
}

ResolvedShard FromSlurm(int count, const EnvLookup& env) {
  const std::string why = "a Slurm array task has it";
  const long long id = EnvInt(env, "SLURM_ARRAY_TASK_ID", why);
  if (count > 0) {
    // The array index is the shard index: what a resubmission of selected tasks
    // (--array=3,7 of a 0-based array of N) needs.
    return Checked(id, count, "--shard-count",
                   "Slurm array task " + Assign("SLURM_ARRAY_TASK_ID", id) +
                       " as shard index, --shard-count " + std::to_string(count));
  }
  const long long n = EnvInt(env, "SLURM_ARRAY_TASK_COUNT", why);
  const long long lo = EnvInt(env, "SLURM_ARRAY_TASK_MIN", why);
  const long long hi = EnvInt(env, "SLURM_ARRAY_TASK_MAX", why);
  const long long step = env("SLURM_ARRAY_TASK_STEP") ? EnvInt(env, "SLURM_ARRAY_TASK_STEP", why) : 1;
  const std::string array = Assign("SLURM_ARRAY_TASK_MIN", lo) + ", " + Assign("SLURM_ARRAY_TASK_MAX", hi) +
                            ", " + Assign("SLURM_ARRAY_TASK_STEP", step) + ", " +
                            Assign("SLURM_ARRAY_TASK_COUNT", n);
  if (n < 1 || step < 1 || lo > hi || lo + (n - 1) * step != hi) {
    throw InputError("SLURM_ARRAY_TASK_COUNT", "",
                     "an evenly spaced Slurm array (--array=A-B or A-B:S) for --shard auto, got " + array +
                         "; for selected tasks (--array=3,7) give the shard count with --shard-count N, then "
                         "SLURM_ARRAY_TASK_ID is the shard index");
  }
  if (id < lo || id > hi || (id - lo) % step != 0) {
    throw InputError("SLURM_ARRAY_TASK_ID", "",
                     "a task of the array " + array + ", got " + std::to_string(id));
  }
  const long long index = (id - lo) / step;
  return Checked(index, n, "SLURM_ARRAY_TASK_COUNT",
                 "Slurm array task " + Assign("SLURM_ARRAY_TASK_ID", id) + " of " + array);
}

ResolvedShard FromKubernetes(int count, const EnvLookup& env) {
  const long long index = EnvInt(env, "JOB_COMPLETION_INDEX", "a Kubernetes Indexed Job's pod has it");
  const std::string origin = "Kubernetes Indexed Job " + Assign("JOB_COMPLETION_INDEX", index);
  if (count > 0)
    return Checked(index, count, "--shard-count", origin + ", --shard-count " + std::to_string(count));
  if (!env("CPSIM_SHARD_COUNT")) {
    throw InputError("--shard-count", "",
                     "the shard count of a Kubernetes Indexed Job (JOB_COMPLETION_INDEX is set): pass "
                     "--shard-count N or set CPSIM_SHARD_COUNT to the Job's completions");
  }
  const long long n = EnvInt(env, "CPSIM_SHARD_COUNT", "the Job's completions");
  return Checked(index, n, "CPSIM_SHARD_COUNT", origin + ", " + Assign("CPSIM_SHARD_COUNT", n));
}

}  // namespace

ResolvedShard ResolveShard(const std::string& text, int count, const EnvLookup& env,
                           const std::string& source) {
  if (count < 0 || count > kMaxShards) {
    throw InputError(
        "--shard-count", "",
        "a shard count in [1, " + std::to_string(kMaxShards) + "], got " + std::to_string(count));
  }
  if (text != "auto") {
    if (count > 0)
      throw InputError("--shard-count", "", "--shard auto (--shard " + text + " gives the count)");
    return {Shard::Parse(text, source), source + " " + text};
  }
  const bool slurm = env("SLURM_ARRAY_TASK_ID").has_value();
  const bool k8s = env("JOB_COMPLETION_INDEX").has_value();
  if (slurm && k8s) {
    throw InputError(
        source, "",
        "one scheduler for --shard auto, but both SLURM_ARRAY_TASK_ID and JOB_COMPLETION_INDEX are set "
        "(pass --shard I/N)");
  }
  if (slurm) return FromSlurm(count, env);
  if (k8s) return FromKubernetes(count, env);
  if (env("SLURM_JOB_ID")) {
    throw InputError(source, "",
                     "a Slurm array task for --shard auto, but this Slurm job is not an array (no "
                     "SLURM_ARRAY_TASK_ID): submit with sbatch --array=0-N-1, or pass --shard I/N");
  }
  throw InputError(
      source, "",
      "a batch scheduler's environment for --shard auto: SLURM_ARRAY_TASK_ID (a Slurm array job) or "
      "JOB_COMPLETION_INDEX (a Kubernetes Indexed Job), neither is set; pass --shard I/N otherwise");
}

}  // namespace cpsim
