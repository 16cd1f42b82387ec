// Staged loading of a PMB body: explicit velocity-Verlet time stepping, or
// adaptive dynamic relaxation (adr.cpp), with prescribed-displacement drives.
#include "peridyn/simulation.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "body.hpp"
#include "geometry.hpp"
#include "simulation_impl.hpp"

namespace peridyn {

using Clock = std::chrono::steady_clock;
using detail::SimulationState;

nlohmann::json RunSummary::to_json() const {
    nlohmann::json j;
    j["status"] = status == Status::succeeded   ? "succeeded"
                  : status == Status::cancelled ? "cancelled"
                                                : "failed";
    if (!error.empty()) j["error"] = error;
    j["particles"] = particles;
    j["bonds"] = bonds;
    j["broken_bonds"] = broken_bonds;
    j["steps"] = steps;
    j["dt_s"] = dt;
    j["stable_dt_s"] = stable_dt;
    j["wall_s"] = wall_s;
    j["kernel_s"] = kernel_s;
    j["neighbor_search_s"] = neighbor_search_s;
    j["bond_evaluations_per_s"] = bond_evaluations_per_s;
    j["bytes_per_bond"] = bytes_per_bond;
    j["bond_kernel"] = bond_kernel;
    j["threads"] = threads;
    j["ranks"] = ranks;
    if (ranks > 1)
        j["decomposition"] = {
            {"method", "recursive coordinate bisection"},
            {"ghost_fraction", ghost_fraction},
            {"duplicated_bond_fraction", duplicated_bond_fraction},
            {"exchange_bytes_per_step", exchange_bytes_per_step},
            {"max_rank_exchange_bytes_per_step", max_rank_exchange_bytes_per_step},
            {"rank_force_s", rank_force_s},
            {"rank_exchange_s", rank_exchange_s}};
    j["integrator"] = integrator;
    j["solver"] = solver;
    j["contact"] = false;  // no short-range contact pass: bonds only
    j["thickness_treatment"] = thickness_treatment;
    j["warnings"] = nlohmann::json::array();
    for (const auto& w : warnings)
        j["warnings"].push_back({{"path", w.path}, {"message", w.message}});
    if (!separated_stages.empty()) j["separated_stages"] = separated_stages;
    j["observables"] = nlohmann::json::array();
    for (const auto& o : observables) {
        j["observables"].push_back({{"name", o.name},
                                    {"max_force_N", o.max_force_N},
                                    {"displacement_at_max_m", o.displacement_at_max_m},
                                    {"final_force_N", o.final_force_N},
                                    {"final_displacement_m", o.final_displacement_m}});
    }
    if (!iterations_per_increment.empty()) {
        j["iterations_per_increment"] = iterations_per_increment;
        std::int64_t total = 0;
        for (auto k : iterations_per_increment) total += k;
        j["load_increments"] = iterations_per_increment.size();
        j[solver == "implicit" ? "newton_iterations" : "relaxation_iterations"] = total;
    }
    if (solver == "implicit") {
        j["linear_iterations"] = linear_iterations;
        j["factorizations"] = factorizations;
        j["increment_cuts"] = increment_cuts;
        j["time_s"] = {{"bond_forces", timing.residual_s},
                       {"tangent_assembly", timing.assembly_s},
                       {"preconditioner", timing.factorization_s},
                       {"linear_solves", timing.linear_solve_s}};
    }
    return j;
}

namespace detail {

std::string thickness_text(const Case& c) {
    const auto& d = c.discretization;
    std::string s;
    if (d.layered) {
        s = "layers: " + std::to_string(d.layers) + " over " +
            std::to_string(shape_thickness(c.geometry)) +
            " m (volume h*h*t/layers), layer_spacing " + std::to_string(d.layer_spacing) + " m";
    } else {
        s = "lattice: cubic, spacing " + std::to_string(d.spacing) + " m in x, y and z";
    }
    return s;
}

SimulationState::SimulationState(const Case& c, const RunOptions& options)
    : cs(c),
      options(options),
      domain(decompose(c)),
      body(std::move(domain.local_body)),
      bonds(build_local_family(body, c, options.threads, domain)),
      force(make_force_model(c, options.threads,
                             options.scalar_bond_kernel ? BondKernel::scalar : BondKernel::simd)) {
    const std::int64_t n = body.size();
    position = body.reference;
    displacement.assign(3 * n, 0.0);
    velocity.assign(3 * n, 0.0);
    force_density.assign(3 * n, 0.0);
    prescribed.assign(3 * n, 0);
    prescribed_velocity.assign(3 * n, 0.0);

    for (const auto& [name, r] : c.regions) {
        auto& list = regions[name];
        for (std::int64_t i = 0; i < n; ++i)
            if (region_contains(r, body.reference[3 * i], body.reference[3 * i + 1],
                                body.reference[3 * i + 2]))
                list.push_back(static_cast<std::int32_t>(i));
    }

    if (c.discretization.surface_correction) {
        apply_surface_correction();
        // A ghost's factor needs its whole family: its owner's. (lps keeps no such factors:
        // it calibrates its own in setup, where its two-horizon ghosts have whole families.)
        const std::int64_t np = bonds.padded_particles();
        if (!bonds.surface_factor.empty())
            for (int k = 0; k < 3; ++k) domain.exchange(bonds.surface_factor.data() + k * np, 1);
    }
    force->setup(bonds, body, c.discretization.surface_correction);

    const auto stiffness = stiffness_bound();
    double max_k = 0;
    // Owned particles only: a ghost's family may be incomplete here.
    for (std::int64_t i = 0; i < body.size(); ++i)
        if (domain.owns(i)) max_k = std::max(max_k, stiffness[i]);
    max_k = domain.comm.max(max_k);
    stable_dt = max_k > 0 ? std::sqrt(2.0 * c.material.density / max_k)
                          : std::numeric_limits<double>::infinity();
    dt = c.solver.dt.value_or(c.solver.safety_factor * stable_dt);

    if (c.initial_velocity.present) {
        const auto& iv = c.initial_velocity;
        for (std::int32_t i : regions.at(iv.region)) {
            for (int k = 0; k < 3; ++k) {
                double v = iv.value[k];
                if (iv.linear)
                    for (int m = 0; m < 3; ++m)
                        v += iv.gradient[k][m] * (body.reference[3 * i + m] - iv.origin[m]);
                velocity[3 * i + k] = v;
            }
        }
    }
    for (const auto& k : c.constraints)
        for (std::int32_t i : regions.at(k.region)) velocity[3 * i + int(k.component)] = 0.0;

    global_bonds = bonds.bond_count();
    if (domain.distributed()) {
        for (const auto& [name, list] : regions) {
            std::int64_t owned_count = 0;
            for (std::int32_t i : list) owned_count += domain.owns(i);
            region_size[name] = domain.comm.sum(owned_count);
        }
        std::int64_t ends = 0;
        for (std::int64_t i = 0; i < body.size(); ++i)
            bonds.for_each_in_row(
                i, [&](std::int64_t, std::int32_t j) { ends += domain.owns(i) + domain.owns(j); });
        global_bonds = domain.comm.sum(ends) / 2;
        intact_seen.assign(bonds.intact_bits.begin(), bonds.intact_bits.end());
    }
}

void SimulationState::account_breaks() {
    constexpr int L = BondFamily::lanes;
    for (std::int64_t g = 0; g < bonds.group_count(); ++g)
        for (std::int64_t s = bonds.group_slot[g]; s < bonds.group_slot[g + 1]; ++s) {
            const unsigned gone = intact_seen[s] & ~bonds.intact_bits[s] & 0xffu;
            if (!gone) continue;
            for (int l = 0; l < L; ++l)
                if (gone >> l & 1u) {
                    const std::int64_t i = L * g + l, j = i + bonds.offset[s];
                    broken_ends += domain.owns(i) + domain.owns(j);
                }
            intact_seen[s] = bonds.intact_bits[s];
        }
}

void SimulationState::sync_broken_bonds() {
    if (domain.distributed()) broken_bonds = domain.comm.sum(broken_ends) / 2;
}

void SimulationState::compute_forces(bool breaking) {
    if (domain.distributed()) {
        using Clock = std::chrono::steady_clock;
        const auto t0 = Clock::now();
        domain.exchange(position.data(), 3);
        const auto t1 = Clock::now();
        const std::int64_t newly =
            force->compute(bonds, position, body.volume, force_density, breaking);
        rank_exchange_s += std::chrono::duration<double>(t1 - t0).count();
        rank_force_s += std::chrono::duration<double>(Clock::now() - t1).count();
        // A ghost's force misses bonds held elsewhere: its owner integrates it.
        for (const std::int32_t i : domain.ghosts)
            force_density[3 * std::int64_t(i)] = force_density[3 * std::int64_t(i) + 1] =
                force_density[3 * std::int64_t(i) + 2] = 0.0;
        if (newly > 0) account_breaks();
        ++force_evaluations;
        return;
    }
    broken_bonds += force->compute(bonds, position, body.volume, force_density, breaking);
    ++force_evaluations;
}

std::vector<double> SimulationState::stiffness_bound() const {
    return force->stiffness_sum(bonds, body);
}

void SimulationState::begin_stage(const Stage& stage) {
    std::fill(prescribed.begin(), prescribed.end(), 0);
    std::fill(prescribed_velocity.begin(), prescribed_velocity.end(), 0.0);
    for (const auto& k : cs.constraints)
        for (std::int32_t i : regions.at(k.region))
            prescribed[3 * i + int(k.component)] = 1;  // held at zero
    for (const auto& d : stage.drives) {
        if (d.mode == Drive::Mode::free) continue;
        const double v = d.mode == Drive::Mode::velocity ? d.velocity * cs.solver.rate_scale : 0.0;
        for (std::int32_t i : regions.at(d.region)) {
            const std::int64_t dof = 3 * std::int64_t(i) + int(d.component);
            if (prescribed[dof] && d.mode == Drive::Mode::velocity && v != 0.0)
                continue;  // constraints win
            prescribed[dof] = 1;
            prescribed_velocity[dof] = v;
        }
    }
    for (std::size_t d = 0; d < prescribed.size(); ++d)
        if (prescribed[d]) velocity[d] = prescribed_velocity[d];
}

double SimulationState::mean_displacement(const std::string& region, Component k) const {
    const auto& list = regions.at(region);
    double s = 0;
    if (domain.distributed()) {
        for (std::int32_t i : list) {
            if (!domain.owns(i)) continue;
            s += displacement[3 * i + int(k)];
        }
        return domain.comm.sum(s) / static_cast<double>(region_size.at(region));
    }
    for (std::int32_t i : list) s += displacement[3 * i + int(k)];
    return s / static_cast<double>(list.size());
}

double SimulationState::reaction_force(const std::string& region, Component k) const {
    // The force the drive applies: it balances the internal force on the region's particles.
    double s = 0;
    if (domain.distributed()) {
        for (std::int32_t i : regions.at(region)) {
            if (!domain.owns(i)) continue;
            s -= force_density[3 * i + int(k)] * body.volume[i];
        }
        return domain.comm.sum(s);
    }
    for (std::int32_t i : regions.at(region)) s -= force_density[3 * i + int(k)] * body.volume[i];
    return s;
}

// Each local particle's component of intact bonds, named by its least member (union-find).
std::vector<std::int32_t> SimulationState::intact_components() const {
    const std::int64_t n = body.size();
    std::vector<std::int32_t> parent(n);
    for (std::int64_t i = 0; i < n; ++i) parent[i] = static_cast<std::int32_t>(i);
    auto root = [&](std::int32_t i) {
        while (parent[i] != i) i = parent[i] = parent[parent[i]];
        return i;
    };
    for (std::int64_t i = 0; i < n; ++i)
        bonds.for_each_in_row(i, [&](std::int64_t k, std::int32_t j) {
            if (!bonds.intact(k)) return;
            const std::int32_t ri = root(static_cast<std::int32_t>(i)), rj = root(j);
            if (ri != rj) parent[std::max(ri, rj)] = std::min(ri, rj);
        });
    for (std::int64_t i = 0; i < n; ++i) parent[i] = root(static_cast<std::int32_t>(i));
    return parent;
}

bool SimulationState::regions_separated(const std::string& a, const std::string& b) const {
    if (domain.distributed()) return regions_separated_on_ranks(a, b);
    const std::int64_t n = body.size();
    const auto root = intact_components();
    std::vector<unsigned char> in_a(n, 0);
    for (std::int32_t i : regions.at(a)) in_a[root[i]] = 1;
    for (std::int32_t j : regions.at(b))
        if (in_a[root[j]]) return false;
    return true;
}

// Components over ranks: each local component of intact bonds takes the least
// global particle id among its members' labels, ghosts take their owners' labels,
// until no label falls on any rank; then the regions' labels are compared.
bool SimulationState::regions_separated_on_ranks(const std::string& a, const std::string& b) const {
    const std::int64_t n = body.size();
    const auto root = intact_components();
    std::vector<double> label(n), least(n);  // global ids (< 2^53: exact in double)
    for (std::int64_t i = 0; i < n; ++i) label[i] = double(domain.global_id[i]);
    for (;;) {
        domain.exchange(label.data(), 1);
        std::fill(least.begin(), least.end(), std::numeric_limits<double>::infinity());
        for (std::int64_t i = 0; i < n; ++i) {
            const auto r = root[i];
            least[r] = std::min(least[r], label[i]);
        }
        bool fell = false;
        for (std::int64_t i = 0; i < n; ++i) {
            const double v = least[root[i]];
            if (v < label[i]) label[i] = v, fell = true;
        }
        if (!domain.comm.any(fell)) break;
    }
    std::vector<double> in_a;
    for (std::int32_t i : regions.at(a))
        if (domain.owns(i)) in_a.push_back(label[i]);
    auto all_a = domain.comm.all_gather(in_a);
    std::sort(all_a.begin(), all_a.end());
    bool joined = false;
    for (std::int32_t j : regions.at(b))
        if (domain.owns(j) && std::binary_search(all_a.begin(), all_a.end(), label[j]))
            joined = true;
    return !domain.comm.any(joined);
}

CurvePoint SimulationState::curve_point(int stage_index) {
    sync_broken_bonds();
    CurvePoint p;
    p.step = step;
    p.time_s = time;
    p.stage_index = stage_index;
    p.broken_bonds = broken_bonds;
    for (const auto& o : cs.outputs.observables) {
        p.displacement_m.push_back(
            mean_displacement(o.displacement_region, o.displacement_component));
        p.force_N.push_back(reaction_force(o.force_region, o.force_component));
    }
    return p;
}

std::vector<double> SimulationState::damage() const {
    const std::int64_t n = body.size();
    std::vector<double> intact(n, 0.0);
    const bool by_volume = cs.outputs.volume_weighted_damage;
    for (std::int64_t i = 0; i < n; ++i) {
        bonds.for_each_in_row(i, [&](std::int64_t b, std::int32_t j) {
            if (!bonds.intact(b)) return;
            if (by_volume) {
                const double w = bonds.partial_volume_of(b);  // as in initial_weighted_volume
                intact[i] += w * body.volume[j];
                intact[j] += w * body.volume[i];
            } else {
                intact[i] += 1;
                intact[j] += 1;
            }
        });
    }
    std::vector<double> phi(n, 0.0);
    for (std::int64_t i = 0; i < n; ++i) {
        const double initial =
            by_volume ? bonds.initial_weighted_volume[i] : bonds.initial_bonds[i];
        phi[i] = initial > 0 ? 1.0 - intact[i] / initial : 0.0;
    }
    return phi;
}

DamageSnapshot SimulationState::snapshot(int stage_index) const {
    DamageSnapshot s;
    s.step = step;
    s.time_s = time;
    s.stage_index = stage_index;
    const auto phi = damage();
    if (domain.distributed()) {  // gathered on rank 0
        const auto d = domain.gather(phi.data(), 1);
        const auto u = domain.gather(displacement.data(), 3);
        s.damage.assign(d.begin(), d.end());
        s.displacement.assign(u.begin(), u.end());
        return s;
    }
    s.damage.assign(phi.begin(), phi.end());
    s.displacement.assign(displacement.begin(), displacement.end());
    return s;
}

Energies SimulationState::energies() const {
    Energies e;
    if (domain.distributed()) return energies_on_ranks();
    const std::int64_t n = body.size();
    for (std::int64_t i = 0; i < n; ++i) {
        const double m = cs.material.density * body.volume[i];
        for (int k = 0; k < 3; ++k)
            e.kinetic_J += 0.5 * m * velocity[3 * i + k] * velocity[3 * i + k];
    }
    e.strain_J = force->strain_energy(bonds, body, position);
    return e;
}

Energies SimulationState::energies_on_ranks() const {
    Energies e;
    for (std::int64_t i = 0; i < body.size(); ++i) {
        if (!domain.owns(i)) continue;
        const double m = cs.material.density * body.volume[i];
        for (int k = 0; k < 3; ++k)
            e.kinetic_J += 0.5 * m * velocity[3 * i + k] * velocity[3 * i + k];
    }
    e.strain_J = force->owned_strain_energy(bonds, body, position,
                                            [&](std::int64_t i) { return domain.owns(i); });
    double v[2] = {e.kinetic_J, e.strain_J};
    domain.comm.sum(v, 2);
    return {v[0], v[1]};
}

ParticleState SimulationState::particle_state() const {
    ParticleState p;
    if (domain.distributed()) {  // gathered on rank 0, in the order of one rank
        const auto X = domain.gather(body.reference.data(), 3);
        const auto u = domain.gather(displacement.data(), 3);
        const auto phi = damage();
        p.damage = domain.gather(phi.data(), 1);
        p.volume = domain.gather(body.volume.data(), 1);
        const std::size_t m = p.volume.size();
        p.x.resize(m), p.y.resize(m), p.z.resize(m);
        p.ux.resize(m), p.uy.resize(m), p.uz.resize(m);
        for (std::size_t i = 0; i < m; ++i) {
            p.x[i] = X[3 * i], p.y[i] = X[3 * i + 1], p.z[i] = X[3 * i + 2];
            p.ux[i] = u[3 * i], p.uy[i] = u[3 * i + 1], p.uz[i] = u[3 * i + 2];
        }
        return p;
    }
    const std::int64_t n = body.size();
    p.x.resize(n), p.y.resize(n), p.z.resize(n);
    p.ux.resize(n), p.uy.resize(n), p.uz.resize(n);
    for (std::int64_t i = 0; i < n; ++i) {
        p.x[i] = body.reference[3 * i], p.y[i] = body.reference[3 * i + 1],
        p.z[i] = body.reference[3 * i + 2];
        p.ux[i] = displacement[3 * i], p.uy[i] = displacement[3 * i + 1],
        p.uz[i] = displacement[3 * i + 2];
    }
    p.damage = damage();
    p.volume = body.volume;
    return p;
}

double SimulationState::stage_fraction(const Stage& st, std::int64_t count, bool& done) const {
    switch (st.end.type) {
        case EndCondition::Type::steps:
            done = count >= st.end.steps;
            return double(count) / double(st.end.steps);
        case EndCondition::Type::displacement: {
            const double u = mean_displacement(st.end.region, st.end.component);
            const double u0 = progress.start_displacement, span = st.end.value - u0;
            done = span == 0 || (u - st.end.value) * (u0 - st.end.value) <= 0 ||
                   std::fabs(u - st.end.value) < 1e-9 * std::fabs(span);
            return span != 0 ? std::clamp((u - u0) / span, 0.0, 1.0) : 1.0;
        }
        case EndCondition::Type::force_drop:
            return double(count) / double(st.max_steps);  // unknown in advance: the cap bounds it
    }
    return 0;
}

bool SimulationState::force_dropped(const Stage& st, const CurvePoint& p) {
    if (st.end.type != EndCondition::Type::force_drop) return false;
    const double f = std::fabs(p.force_N[observable_index(st.end.observable)]);
    progress.peak_force = std::max(progress.peak_force, f);
    return progress.peak_force > 0 && f < st.end.fraction * progress.peak_force;
}

std::size_t SimulationState::observable_index(const std::string& name) const {
    const auto& obs = cs.outputs.observables;
    for (std::size_t k = 0; k < obs.size(); ++k)
        if (obs[k].name == name) return k;
    throw std::logic_error("no observable '" + name + "' (the case loader checks this)");
}

Progress SimulationState::progress_report(int stage_index, double fraction,
                                          double elapsed_s) const {
    Progress p;
    p.step = step;
    p.stage_index = stage_index;
    p.stage_name = cs.stages[stage_index].name;
    p.stage_count = int(cs.stages.size());
    p.fraction = fraction;
    p.elapsed_s = elapsed_s;
    p.eta_s = fraction > 1e-6 ? elapsed_s * (1 - fraction) / fraction : -1;
    if (!curve.empty()) {
        p.force_N = curve.back().force_N.at(0);
        p.displacement_m = curve.back().displacement_m.at(0);
    }
    p.broken_bonds = broken_bonds;
    p.load_increment = progress.load_increment;
    return p;
}

Checkpoint SimulationState::checkpoint() const {
    // On several ranks: this rank's part (its local body, ghosts included); a run
    // resumes from the parts of all ranks on the same rank count.
    Checkpoint cp;
    cp.particles = body.size();
    cp.bonds = bonds.bond_count();
    cp.step = step;
    cp.time_s = time;
    cp.broken_bonds = broken_bonds;
    cp.progress = progress;
    cp.displacement = displacement;
    cp.velocity = velocity;
    cp.bond_intact.assign(bonds.intact_bits.begin(), bonds.intact_bits.end());
    cp.curve = curve;
    cp.iterations_per_increment = iterations_per_increment;
    return cp;
}

void SimulationState::restore(const Checkpoint& cp) {
    if (cp.particles != body.size() || cp.bonds != bonds.bond_count() ||
        cp.displacement.size() != displacement.size() || cp.velocity.size() != velocity.size() ||
        cp.bond_intact.size() != bonds.intact_bits.size())
        throw std::invalid_argument("checkpoint of " + std::to_string(cp.particles) +
                                    " particles and " + std::to_string(cp.bonds) +
                                    " bonds does not fit this body (" +
                                    std::to_string(body.size()) + " particles, " +
                                    std::to_string(bonds.bond_count()) + " bonds)");
    if (cp.progress.stage < 0 || cp.progress.stage > int(cs.stages.size()))
        throw std::invalid_argument("checkpoint stage " + std::to_string(cp.progress.stage) +
                                    " is beyond the case's " + std::to_string(cs.stages.size()) +
                                    " stages");
    for (const auto& p : cp.curve)
        if (p.force_N.size() != cs.outputs.observables.size())
            throw std::invalid_argument("checkpoint curve has " + std::to_string(p.force_N.size()) +
                                        " observables, the case " +
                                        std::to_string(cs.outputs.observables.size()));
    step = cp.step;
    time = cp.time_s;
    broken_bonds = cp.broken_bonds;
    progress = cp.progress;
    displacement = cp.displacement;
    velocity = cp.velocity;
    // Bonds broken in the checkpoint stay broken (and only bonds this body has count as intact).
    for (std::size_t s = 0; s < bonds.intact_bits.size(); ++s)
        bonds.intact_bits[s] = static_cast<std::uint8_t>(bonds.intact_bits[s] & cp.bond_intact[s]);
    curve = cp.curve;
    iterations_per_increment = cp.iterations_per_increment;
    for (std::size_t d = 0; d < position.size(); ++d)
        position[d] = body.reference[d] + displacement[d];
    if (domain.distributed()) {
        // Every bond not intact broke during the run: count the owned ends of each.
        broken_ends = 0;
        for (std::size_t k = 0; k < intact_seen.size(); ++k) intact_seen[k] = bonds.mask[k];
        account_breaks();
        const std::int64_t recorded = broken_bonds;
        sync_broken_bonds();
        if (domain.comm.any(broken_bonds != recorded))
            throw std::invalid_argument("the checkpoint's parts hold " +
                                        std::to_string(broken_bonds) +
                                        " broken bonds, its record " + std::to_string(recorded) +
                                        ": parts of different steps or runs");
    }
}

}  // namespace detail

struct Simulation::Impl {
    Clock::time_point created = Clock::now();
    detail::SimulationState state;
    Impl(const Case& c, const RunOptions& o) : state(c, o) {
        state.setup_s = std::chrono::duration<double>(Clock::now() - created).count() -
                        state.bonds.neighbor_search_s;
    }
};

Simulation::Simulation(const Case& c, RunOptions options)
    : impl_(std::make_unique<Impl>(c, options)) {}
Simulation::Simulation(const Case& c, RunOptions options, const Checkpoint& from)
    : impl_(std::make_unique<Impl>(c, options)) {
    impl_->state.restore(from);
}
Checkpoint Simulation::checkpoint() const { return impl_->state.checkpoint(); }
Simulation::~Simulation() = default;

RunSummary Simulation::run(RunObserver& observer) {
    auto& s = impl_->state;
    RunSummary summary;
    summary.particles = s.domain.global_particles;
    summary.bonds = s.global_bonds;
    summary.ranks = s.domain.comm.size();
    if (s.domain.distributed()) {
        // Measured on this decomposition: ghosts over particles, bonds evaluated on two
        // ranks over all bonds, and the bytes of one position exchange (3 doubles per ghost).
        std::int64_t v[2] = {s.body.size() - s.domain.owned, s.bonds.bond_count()};
        s.domain.comm.sum(v, 2);
        std::int64_t most = 24 * (s.body.size() - s.domain.owned);
        s.domain.comm.max(&most, 1);
        summary.ghost_fraction = double(v[0]) / double(summary.particles);
        summary.duplicated_bond_fraction = double(v[1] - s.global_bonds) / double(s.global_bonds);
        summary.exchange_bytes_per_step = 24.0 * double(v[0]);
        summary.max_rank_exchange_bytes_per_step = double(most);
    }
    summary.dt = s.dt;
    summary.stable_dt = s.stable_dt;
    summary.neighbor_search_s = s.bonds.neighbor_search_s;
    // lps walks the slots twice per step (dilatation, then force).
    summary.bytes_per_bond = s.bonds.bytes_per_bond() * s.force->slot_passes();
    summary.threads = s.force->threads();
    summary.bond_kernel = s.force->kernel() == detail::BondKernel::simd
                              ? detail::ForceModel::simd_name()
                              : "scalar";
    summary.thickness_treatment = detail::thickness_text(s.cs);
    summary.solver = to_string(s.cs.solver.type);
    summary.integrator =
        s.cs.solver.type == Solver::Type::adr ? "adaptive dynamic relaxation (Kilic & Madenci 2010)"
        : s.cs.solver.type == Solver::Type::implicit
            ? "implicit quasi-static (Newton, consistent tangent, preconditioned CG)"
        : s.cs.solver.integrator == Solver::Integrator::study
            ? "the study's scheme (v += a dt, u += (v_old + v_new) dt / 2)"
            : "velocity Verlet";
    for (const auto& w : s.cs.warnings) {
        summary.warnings.push_back(w);
        observer.on_message(w.to_string());
    }
    if (s.dt > s.stable_dt) {
        observer.on_message("time step " + std::to_string(s.dt) +
                            " s exceeds the stability bound " + std::to_string(s.stable_dt) + " s");
    }
    observer.on_body_ready(s.particle_state());

    const auto t0 = Clock::now();
    const std::int64_t evaluations0 = s.force_evaluations;
    const bool quasi_static = s.cs.solver.type != Solver::Type::explicit_dynamics;
    s.compute_forces(!quasi_static);  // forces of the initial configuration for the first half kick
    if (s.cs.solver.type == Solver::Type::adr) {
        detail::run_adr(s, observer, summary);
    } else if (s.cs.solver.type == Solver::Type::implicit) {
        detail::run_implicit(s, observer, summary);
    } else {
        detail::run_explicit(s, observer, summary);
    }
    const double kernel_s =
        s.domain.comm.max(std::chrono::duration<double>(Clock::now() - t0).count());
    s.sync_broken_bonds();
    if (s.domain.distributed()) {
        const auto all =
            s.domain.comm.all_gather(std::vector<double>{s.rank_force_s, s.rank_exchange_s});
        for (std::size_t r = 0; r + 1 < all.size(); r += 2) {
            summary.rank_force_s.push_back(all[r]);
            summary.rank_exchange_s.push_back(all[r + 1]);
        }
    }
    summary.kernel_s = kernel_s;
    summary.iterations_per_increment = s.iterations_per_increment;
    summary.newton_iterations = s.newton_iterations;
    summary.linear_iterations = s.linear_iterations;
    summary.factorizations = s.factorizations;
    summary.increment_cuts = s.increment_cuts;
    summary.timing = s.timing;
    summary.steps = s.step;
    summary.broken_bonds = s.broken_bonds;
    summary.bond_evaluations_per_s =
        kernel_s > 0 ? double(s.force_evaluations - evaluations0) * double(summary.bonds) / kernel_s
                     : 0;
    summary.wall_s = kernel_s + s.domain.comm.max(s.bonds.neighbor_search_s + s.setup_s);

    for (std::size_t o = 0; o < s.cs.outputs.observables.size(); ++o) {
        ObservableSummary os;
        os.name = s.cs.outputs.observables[o].name;
        for (const auto& p : s.curve) {
            if (std::fabs(p.force_N[o]) > std::fabs(os.max_force_N)) {
                os.max_force_N = p.force_N[o];
                os.displacement_at_max_m = p.displacement_m[o];
            }
        }
        if (!s.curve.empty()) {
            os.final_force_N = s.curve.back().force_N[o];
            os.final_displacement_m = s.curve.back().displacement_m[o];
        }
        summary.observables.push_back(os);
    }
    observer.on_snapshot(s.snapshot(std::max(0, int(s.cs.stages.size()) - 1)));
    return summary;
}

std::int64_t Simulation::particle_count() const { return impl_->state.domain.global_particles; }
std::int64_t Simulation::bond_count() const { return impl_->state.global_bonds; }
ParticleState Simulation::state() const { return impl_->state.particle_state(); }
const std::vector<CurvePoint>& Simulation::curve() const { return impl_->state.curve; }
Energies Simulation::energies() const { return impl_->state.energies(); }
double Simulation::dt() const { return impl_->state.dt; }
double Simulation::stable_dt() const { return impl_->state.stable_dt; }
const std::vector<std::int32_t>& Simulation::region(const std::string& name) const {
    return impl_->state.regions.at(name);
}

}  // namespace peridyn
