/*
 * SPDX-License-Identifier: GPL-2.0-only
 *
 * A building modelled as a vertical polygonal prism, as in the VTOPA paper's
 * system model: a simple footprint polygon (convex or not) at ground level
 * extruded to a flat roof.
 */
#ifndef VTOPA_BUILDING_PRISM_H
#define VTOPA_BUILDING_PRISM_H

#include "ns3/vector.h"

#include <array>
#include <string>
#include <vector>

namespace ns3
{

/**
 * \ingroup propagation
 * \brief A vertical prism over a simple polygon, triangulated for ray tests.
 *
 * The walls are two triangles per footprint edge and the roof is the
 * footprint triangulated by ear clipping, so non-convex footprints are
 * represented exactly.  Segment tests use the Möller–Trumbore ray–triangle
 * algorithm (Möller & Trumbore, "Fast, minimum storage ray-triangle
 * intersection", 1997) to find where a segment crosses the prism's surface;
 * a segment is blocked when a stretch of it between two such crossings lies
 * strictly inside the prism, so a segment that only grazes an edge or a face
 * is not blocked.
 */
class BuildingPrism
{
  public:
    using Triangle = std::array<Vector, 3>;

    /**
     * \param id an identifier used in messages
     * \param footprint the footprint's vertices in order (x, y), not closed
     * \param height the roof height above the ground (z = 0), in metres
     *
     * The footprint must be a simple polygon with at least 3 vertices; use
     * ValidateFootprint() first to get a readable reason when it is not.
     */
    BuildingPrism(std::string id, std::vector<Vector2D> footprint, double height);

    /**
     * \brief Why a footprint cannot make a prism, or "" when it can.
     * \param footprint the vertices in order
     * \return a sentence naming the problem and its fix, or an empty string
     */
    static std::string ValidateFootprint(const std::vector<Vector2D>& footprint);

    /// \return the identifier given at construction
    const std::string& GetId() const;
    /// \return the footprint vertices
    const std::vector<Vector2D>& GetFootprint() const;
    /// \return the roof height in metres
    double GetHeight() const;
    /// \return the triangles of walls and roof
    const std::vector<Triangle>& GetTriangles() const;
    /// \return the footprint's area in square metres
    double GetFootprintArea() const;
    /// \return the footprint's centroid
    Vector2D GetFootprintCentroid() const;

    /**
     * \brief Shortest distance between this footprint's boundary and another's.
     * \param other the other building
     * \return the gap in metres (0 when the footprints touch)
     */
    double FootprintGap(const BuildingPrism& other) const;

    /**
     * \brief Whether a point lies strictly inside the prism.
     * \param p the point
     * \return true when p is inside the footprint and 0 < z < height
     */
    bool IsInside(const Vector& p) const;

    /**
     * \brief Whether a point's (x, y) lies inside or on the footprint.
     * \param x,y the point
     * \return true when inside or within the tolerance of the boundary
     */
    bool FootprintContains(double x, double y) const;

    /**
     * \brief Whether the segment a-b passes through the prism's interior.
     * \param a one end of the segment
     * \param b the other end
     * \return true when the building blocks the line of sight a-b
     */
    bool BlocksSegment(const Vector& a, const Vector& b) const;

    /**
     * \brief Möller–Trumbore: where the segment a + t (b - a) crosses a triangle.
     * \param a segment start
     * \param b segment end
     * \param tri the triangle
     * \param[out] t the segment parameter of the crossing, in [0, 1]
     * \return true when the segment meets the closed triangle
     */
    static bool SegmentTriangle(const Vector& a, const Vector& b, const Triangle& tri, double& t);

    /// Tolerance, in metres, for "on the boundary" decisions.
    static constexpr double kEpsilon = 1e-9;

  private:
    void Triangulate();

    std::string m_id;
    std::vector<Vector2D> m_footprint;
    double m_height;
    std::vector<Triangle> m_triangles;
    Vector m_boxMin; //!< axis-aligned bounding box, for the broad phase
    Vector m_boxMax;
};

} // namespace ns3

#endif /* VTOPA_BUILDING_PRISM_H */
