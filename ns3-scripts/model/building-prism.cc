/*
 * SPDX-License-Identifier: GPL-2.0-only
 */
#include "building-prism.h"

#include "ns3/log.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace ns3
{

NS_LOG_COMPONENT_DEFINE("BuildingPrism");

namespace
{

Vector
Sub(const Vector& a, const Vector& b)
{
    return Vector(a.x - b.x, a.y - b.y, a.z - b.z);
}

double
Dot(const Vector& a, const Vector& b)
{
    return a.x * b.x + a.y * b.y + a.z * b.z;
}

Vector
Cross(const Vector& a, const Vector& b)
{
    return Vector(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}

double
Norm(const Vector& a)
{
    return std::sqrt(Dot(a, a));
}

/// Twice the signed area of triangle (a, b, c): > 0 when counter-clockwise.
double
Orient(const Vector2D& a, const Vector2D& b, const Vector2D& c)
{
    return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
}

double
SignedArea(const std::vector<Vector2D>& poly)
{
    double twice = 0.0;
    for (size_t i = 0; i < poly.size(); ++i)
    {
        const Vector2D& p = poly[i];
        const Vector2D& q = poly[(i + 1) % poly.size()];
        twice += p.x * q.y - q.x * p.y;
    }
    return 0.5 * twice;
}

/// Distance from point p to segment a-b in the plane.
double
PointSegmentDistance(const Vector2D& p, const Vector2D& a, const Vector2D& b)
{
    double dx = b.x - a.x;
    double dy = b.y - a.y;
    double len2 = dx * dx + dy * dy;
    double t = len2 > 0 ? ((p.x - a.x) * dx + (p.y - a.y) * dy) / len2 : 0.0;
    t = std::clamp(t, 0.0, 1.0);
    double ex = a.x + t * dx - p.x;
    double ey = a.y + t * dy - p.y;
    return std::sqrt(ex * ex + ey * ey);
}

/// Whether closed segments p1-p2 and q1-q2 share a point.
bool
SegmentsIntersect(const Vector2D& p1, const Vector2D& p2, const Vector2D& q1, const Vector2D& q2)
{
    const double eps = BuildingPrism::kEpsilon;
    double d1 = Orient(q1, q2, p1);
    double d2 = Orient(q1, q2, p2);
    double d3 = Orient(p1, p2, q1);
    double d4 = Orient(p1, p2, q2);
    if (((d1 > eps && d2 < -eps) || (d1 < -eps && d2 > eps)) &&
        ((d3 > eps && d4 < -eps) || (d3 < -eps && d4 > eps)))
    {
        return true;
    }
    return PointSegmentDistance(p1, q1, q2) < eps || PointSegmentDistance(p2, q1, q2) < eps ||
           PointSegmentDistance(q1, p1, p2) < eps || PointSegmentDistance(q2, p1, p2) < eps;
}

std::string
Fmt(const Vector2D& p)
{
    std::ostringstream os;
    os << "(" << p.x << ", " << p.y << ")";
    return os.str();
}

} // namespace

BuildingPrism::BuildingPrism(std::string id, std::vector<Vector2D> footprint, double height)
    : m_id(std::move(id)),
      m_footprint(std::move(footprint)),
      m_height(height)
{
    NS_LOG_FUNCTION(this << m_id << height);
    // Work counter-clockwise so that ears are the convex (left-turn) vertices.
    if (SignedArea(m_footprint) < 0)
    {
        std::reverse(m_footprint.begin(), m_footprint.end());
    }
    m_boxMin = Vector(m_footprint[0].x, m_footprint[0].y, 0.0);
    m_boxMax = Vector(m_footprint[0].x, m_footprint[0].y, m_height);
    for (const auto& p : m_footprint)
    {
        m_boxMin.x = std::min(m_boxMin.x, p.x);
        m_boxMin.y = std::min(m_boxMin.y, p.y);
        m_boxMax.x = std::max(m_boxMax.x, p.x);
        m_boxMax.y = std::max(m_boxMax.y, p.y);
    }
    Triangulate();
}

std::string
BuildingPrism::ValidateFootprint(const std::vector<Vector2D>& fp)
{
    const size_t n = fp.size();
    if (n < 3)
    {
        return "has " + std::to_string(n) + " vertices; a footprint needs at least 3";
    }
    for (const auto& p : fp)
    {
        if (!std::isfinite(p.x) || !std::isfinite(p.y))
        {
            return "has a vertex that is not a finite number";
        }
    }
    if (std::hypot(fp[0].x - fp[n - 1].x, fp[0].y - fp[n - 1].y) < kEpsilon)
    {
        return "repeats its first vertex " + Fmt(fp[0]) +
               " at the end; footprints are closed implicitly: drop the last vertex";
    }
    for (size_t i = 0; i < n; ++i)
    {
        const Vector2D& a = fp[i];
        const Vector2D& b = fp[(i + 1) % n];
        if (std::hypot(b.x - a.x, b.y - a.y) < kEpsilon)
        {
            return "repeats vertex " + std::to_string(i) + " " + Fmt(a) +
                   " (a zero-length edge, so the polygon is not closed properly): remove the "
                   "duplicate";
        }
    }
    for (size_t i = 0; i < n; ++i)
    {
        for (size_t j = i + 1; j < n; ++j)
        {
            bool adjacent = (j == i + 1) || (i == 0 && j == n - 1);
            if (adjacent)
            {
                continue;
            }
            if (SegmentsIntersect(fp[i], fp[(i + 1) % n], fp[j], fp[(j + 1) % n]))
            {
                return "is self-intersecting: edge " + std::to_string(i) + " " + Fmt(fp[i]) +
                       "-" + Fmt(fp[(i + 1) % n]) + " meets edge " + std::to_string(j) + " " +
                       Fmt(fp[j]) + "-" + Fmt(fp[(j + 1) % n]) +
                       "; list the vertices in order around the building";
            }
        }
    }
    if (std::fabs(SignedArea(fp)) < 1e-6)
    {
        return "has zero area (its vertices are collinear): it is not a closed polygon";
    }
    return "";
}

void
BuildingPrism::Triangulate()
{
    const size_t n = m_footprint.size();
    // Walls: two triangles per edge.
    for (size_t i = 0; i < n; ++i)
    {
        const Vector2D& p = m_footprint[i];
        const Vector2D& q = m_footprint[(i + 1) % n];
        Vector p0(p.x, p.y, 0.0);
        Vector q0(q.x, q.y, 0.0);
        Vector p1(p.x, p.y, m_height);
        Vector q1(q.x, q.y, m_height);
        m_triangles.push_back({p0, q0, q1});
        m_triangles.push_back({p0, q1, p1});
    }
    // Roof: ear clipping of the (counter-clockwise) footprint.
    std::vector<size_t> idx(n);
    for (size_t i = 0; i < n; ++i)
    {
        idx[i] = i;
    }
    size_t guard = 0;
    while (idx.size() > 3 && guard < 10 * n * n)
    {
        ++guard;
        bool clipped = false;
        for (size_t k = 0; k < idx.size(); ++k)
        {
            const Vector2D& a = m_footprint[idx[(k + idx.size() - 1) % idx.size()]];
            const Vector2D& b = m_footprint[idx[k]];
            const Vector2D& c = m_footprint[idx[(k + 1) % idx.size()]];
            if (Orient(a, b, c) <= kEpsilon)
            {
                continue; // reflex or flat vertex: not an ear
            }
            bool empty = true;
            for (size_t m = 0; m < idx.size() && empty; ++m)
            {
                const Vector2D& p = m_footprint[idx[m]];
                if (&p == &a || &p == &b || &p == &c)
                {
                    continue;
                }
                if (Orient(a, b, p) >= -kEpsilon && Orient(b, c, p) >= -kEpsilon &&
                    Orient(c, a, p) >= -kEpsilon)
                {
                    empty = false;
                }
            }
            if (!empty)
            {
                continue;
            }
            m_triangles.push_back(
                {Vector(a.x, a.y, m_height), Vector(b.x, b.y, m_height), Vector(c.x, c.y, m_height)});
            idx.erase(idx.begin() + k);
            clipped = true;
            break;
        }
        if (!clipped)
        {
            break; // numerically degenerate remainder; close with a fan below
        }
    }
    for (size_t k = 1; k + 1 < idx.size(); ++k)
    {
        const Vector2D& a = m_footprint[idx[0]];
        const Vector2D& b = m_footprint[idx[k]];
        const Vector2D& c = m_footprint[idx[k + 1]];
        m_triangles.push_back(
            {Vector(a.x, a.y, m_height), Vector(b.x, b.y, m_height), Vector(c.x, c.y, m_height)});
    }
    NS_LOG_LOGIC("building " << m_id << ": " << m_triangles.size() << " triangles");
}

const std::string&
BuildingPrism::GetId() const
{
    return m_id;
}

const std::vector<Vector2D>&
BuildingPrism::GetFootprint() const
{
    return m_footprint;
}

double
BuildingPrism::GetHeight() const
{
    return m_height;
}

const std::vector<BuildingPrism::Triangle>&
BuildingPrism::GetTriangles() const
{
    return m_triangles;
}

double
BuildingPrism::GetFootprintArea() const
{
    return std::fabs(SignedArea(m_footprint));
}

Vector2D
BuildingPrism::GetFootprintCentroid() const
{
    double a = 0.0;
    double cx = 0.0;
    double cy = 0.0;
    for (size_t i = 0; i < m_footprint.size(); ++i)
    {
        const Vector2D& p = m_footprint[i];
        const Vector2D& q = m_footprint[(i + 1) % m_footprint.size()];
        double w = p.x * q.y - q.x * p.y;
        a += w;
        cx += (p.x + q.x) * w;
        cy += (p.y + q.y) * w;
    }
    return Vector2D(cx / (3.0 * a), cy / (3.0 * a));
}

double
BuildingPrism::FootprintGap(const BuildingPrism& other) const
{
    double best = std::numeric_limits<double>::infinity();
    const auto& f = m_footprint;
    const auto& g = other.m_footprint;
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

bool
BuildingPrism::FootprintContains(double x, double y) const
{
    const size_t n = m_footprint.size();
    bool inside = false;
    Vector2D p(x, y);
    for (size_t i = 0, j = n - 1; i < n; j = i++)
    {
        const Vector2D& a = m_footprint[i];
        const Vector2D& b = m_footprint[j];
        if (PointSegmentDistance(p, a, b) < kEpsilon)
        {
            return true;
        }
        if ((a.y > y) != (b.y > y) && x < (b.x - a.x) * (y - a.y) / (b.y - a.y) + a.x)
        {
            inside = !inside;
        }
    }
    return inside;
}

bool
BuildingPrism::IsInside(const Vector& p) const
{
    if (p.z <= kEpsilon || p.z >= m_height - kEpsilon)
    {
        return false;
    }
    if (!FootprintContains(p.x, p.y))
    {
        return false;
    }
    const size_t n = m_footprint.size();
    Vector2D q(p.x, p.y);
    for (size_t i = 0; i < n; ++i)
    {
        if (PointSegmentDistance(q, m_footprint[i], m_footprint[(i + 1) % n]) < kEpsilon)
        {
            return false; // on a wall
        }
    }
    return true;
}

bool
BuildingPrism::SegmentTriangle(const Vector& a, const Vector& b, const Triangle& tri, double& t)
{
    const double tol = kEpsilon;
    Vector d = Sub(b, a);
    Vector e1 = Sub(tri[1], tri[0]);
    Vector e2 = Sub(tri[2], tri[0]);
    Vector p = Cross(d, e2);
    double det = Dot(e1, p);
    double scale = Norm(d) * Norm(e1) * Norm(e2);
    if (std::fabs(det) <= 1e-12 * scale)
    {
        return false; // segment parallel to the triangle's plane
    }
    double inv = 1.0 / det;
    Vector s = Sub(a, tri[0]);
    double u = Dot(s, p) * inv;
    if (u < -tol || u > 1.0 + tol)
    {
        return false;
    }
    Vector q = Cross(s, e1);
    double v = Dot(d, q) * inv;
    if (v < -tol || u + v > 1.0 + tol)
    {
        return false;
    }
    t = Dot(e2, q) * inv;
    return t >= -tol && t <= 1.0 + tol;
}

bool
BuildingPrism::BlocksSegment(const Vector& a, const Vector& b) const
{
    // Broad phase: slab test of the segment against the bounding box.
    double t0 = 0.0;
    double t1 = 1.0;
    const double lo[3] = {m_boxMin.x, m_boxMin.y, m_boxMin.z};
    const double hi[3] = {m_boxMax.x, m_boxMax.y, m_boxMax.z};
    const double o[3] = {a.x, a.y, a.z};
    const double d[3] = {b.x - a.x, b.y - a.y, b.z - a.z};
    for (int k = 0; k < 3; ++k)
    {
        if (std::fabs(d[k]) < 1e-15)
        {
            if (o[k] < lo[k] - kEpsilon || o[k] > hi[k] + kEpsilon)
            {
                return false;
            }
            continue;
        }
        double ta = (lo[k] - o[k]) / d[k];
        double tb = (hi[k] - o[k]) / d[k];
        t0 = std::max(t0, std::min(ta, tb));
        t1 = std::min(t1, std::max(ta, tb));
        if (t0 > t1 + kEpsilon)
        {
            return false;
        }
    }
    // Narrow phase: crossings of the surface, then is any stretch between
    // consecutive crossings inside the prism?
    std::vector<double> ts = {0.0, 1.0};
    for (const auto& tri : m_triangles)
    {
        double t;
        if (SegmentTriangle(a, b, tri, t))
        {
            ts.push_back(std::clamp(t, 0.0, 1.0));
        }
    }
    std::sort(ts.begin(), ts.end());
    for (size_t i = 0; i + 1 < ts.size(); ++i)
    {
        if (ts[i + 1] - ts[i] < 1e-12)
        {
            continue;
        }
        double tm = 0.5 * (ts[i] + ts[i + 1]);
        Vector mid(a.x + tm * d[0], a.y + tm * d[1], a.z + tm * d[2]);
        if (IsInside(mid))
        {
            return true;
        }
    }
    return false;
}

} // namespace ns3
