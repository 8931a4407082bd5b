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

namespace
{

double
PointSegmentDistance(const Vector2D& p, const Vector2D& a, const Vector2D& b)
{
    double dx = b.x - a.x;
    double dy = b.y - a.y;
    double len2 = dx * dx + dy * dy;
    double t = len2 > 0 ? std::clamp(((p.x - a.x) * dx + (p.y - a.y) * dy) / len2, 0.0, 1.0) : 0.0;
    return std::hypot(a.x + t * dx - p.x, a.y + t * dy - p.y);
}

/// Shortest distance between two footprints' boundaries (0 if they touch).
double
FootprintGap(const BuildingPrism& one, const BuildingPrism& two)
{
    double best = std::numeric_limits<double>::infinity();
    const auto& f = one.GetFootprint();
    const auto& g = two.GetFootprint();
    for (size_t i = 0; i < f.size(); ++i)
    {
        for (size_t j = 0; j < g.size(); ++j)
        {
            best = std::min(best, PointSegmentDistance(f[i], g[j], g[(j + 1) % g.size()]));
            best = std::min(best, PointSegmentDistance(g[j], f[i], f[(i + 1) % f.size()]));
        }
    }
    return best;
}

} // namespace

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
                nearestGap = std::min(nearestGap, FootprintGap(buildings[i], buildings[j]));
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
