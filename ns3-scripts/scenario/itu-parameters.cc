/*
 * SPDX-License-Identifier: GPL-2.0-only
 */
#include "itu-parameters.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ns3
{
namespace vtopa
{


ItuParameters
DeriveItuParameters(const std::vector<BuildingPrism>& buildings)
{
    ItuParameters p{20.0, 20.0, 50.0, 45.0, 80.0}; // ns-3's defaults
    const size_t n = buildings.size();
    if (n == 0)
    {
        return p;
    }
    double heights = 0.0;
    double xmin = std::numeric_limits<double>::infinity();
    double ymin = xmin;
    double xmax = -xmin;
    double ymax = -xmin;
    for (const auto& b : buildings)
    {
        heights += b.GetHeight();
        for (const auto& v : b.GetFootprint())
        {
            xmin = std::min(xmin, v.x);
            xmax = std::max(xmax, v.x);
            ymin = std::min(ymin, v.y);
            ymax = std::max(ymax, v.y);
        }
    }
    p.rooftopLevelM = std::min(90.0, heights / n);
    p.buildingsExtendM = std::max(1.0, std::max(xmax - xmin, ymax - ymin));
    if (n >= 2)
    {
        double separation = 0.0;
        double gap = 0.0;
        for (size_t i = 0; i < n; ++i)
        {
            double nearestCentroid = std::numeric_limits<double>::infinity();
            double nearestGap = std::numeric_limits<double>::infinity();
            Vector2D ci = buildings[i].GetFootprintCentroid();
            for (size_t j = 0; j < n; ++j)
            {
                if (i == j)
                {
                    continue;
                }
                Vector2D cj = buildings[j].GetFootprintCentroid();
                nearestCentroid = std::min(nearestCentroid, std::hypot(ci.x - cj.x, ci.y - cj.y));
                nearestGap = std::min(nearestGap, buildings[i].FootprintGap(buildings[j]));
            }
            separation += nearestCentroid;
            gap += nearestGap;
        }
        p.buildingSeparationM = separation / n;
        p.streetWidthM = std::max(1.0, gap / n);
    }
    return p;
}

} // namespace vtopa
} // namespace ns3
