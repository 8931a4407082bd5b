/*
 * SPDX-License-Identifier: GPL-2.0-only
 *
 * ITU-R P.1411 over-rooftop parameters derived from a scene's buildings.
 */
#ifndef VTOPA_ITU_PARAMETERS_H
#define VTOPA_ITU_PARAMETERS_H

#include "../model/building-prism.h"

#include <vector>

namespace ns3
{
namespace vtopa
{

/// The street-geometry parameters of ItuR1411NlosOverRooftopPropagationLossModel.
struct ItuParameters
{
    double rooftopLevelM;        //!< h_r
    double streetWidthM;         //!< w
    double buildingSeparationM;  //!< b
    double streetOrientationDeg; //!< phi
    double buildingsExtendM;     //!< l
};

/**
 * \brief The scene rule (documented in docs/simulator.md):
 *  - rooftop level h_r: the mean roof height of the buildings (capped at 90 m,
 *    the model's limit);
 *  - building separation b: the mean, over buildings, of the distance from a
 *    footprint's centroid to the nearest other footprint's centroid;
 *  - street width w: the mean, over buildings, of the gap between a footprint
 *    and the nearest other footprint (shortest edge-to-edge distance), at
 *    least 1 m;
 *  - buildings extend l: the larger side of the bounding box of all
 *    footprints;
 *  - street orientation phi: 45 degrees (ns-3's default; a scene has no single
 *    street direction).
 * With no building, ns-3's defaults (20, 20, 50, 45, 80); with one, b and w
 * keep ns-3's defaults.
 * \param buildings the scene's buildings
 * \return the parameters
 */
ItuParameters DeriveItuParameters(const std::vector<BuildingPrism>& buildings);

} // namespace vtopa
} // namespace ns3

#endif /* VTOPA_ITU_PARAMETERS_H */
