// The study's published values (model.md): its Table 1, its time step and the loading
// rate of its Fig. 4. The tables and the report compare with these and nothing else.
#pragma once

namespace peridyn::study::detail {

// The study's Table 1: in-plane tearing after a pre-bend of Delta_y.
struct StudyRow {
    int dy_mm;
    double dx_stage1_mm, dx_at_max_mm, max_fx_N;
};
inline constexpr StudyRow kStudyTable1[] = {
    {0, 0.00, 3.36, 827}, {1, 0.59, 3.44, 811}, {2, 1.43, 3.57, 754}, {3, 2.26, 4.36, 689}};

// How much pre-bending to Delta_y = 3 mm changes the study's max F_x, % (-16.7: the
// "about 17%" of its conclusions).
inline constexpr double kStudyPrebendChangePercent =
    100 * (kStudyTable1[3].max_fx_N - kStudyTable1[0].max_fx_N) / kStudyTable1[0].max_fx_N;

// The study as written (its Fig. 4 and its stated discretization): the rate of
// the loaded particles at step 500, 1.29e-6 m in 75 us = 17.2 mm/s, over the
// stated 2 mm/min; and its time step.
inline constexpr double kStudyRateScale = 516;
inline constexpr double kStudyDt = 0.15e-6;

}  // namespace peridyn::study::detail
