// voropp-bench: times voro++'s library on the cells `cleave-bench patterns` compares.
//
// Usage: voropp-bench SITES   (one "id x y z" line per site, all inside the cube [-1,1]^3)
//
// Reads the sites (not timed), then times, in one process: the container set up as
// voro++'s own command line does (a pre_container, guess_optimal blocks), every cell
// computed with its neighbours, and per cell the vertices, face vertex lists, neighbours,
// face normals, face areas, volume and centroid appended to flat arrays (what Cleave's
// voronoi_cells returns). Prints one JSON object: the time and checks (counts, volume).
#include <voro++/voro++.hh>

#include <chrono>
#include <cstdio>
#include <vector>

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: voropp-bench SITES\n");
        return 2;
    }
    std::FILE* in = std::fopen(argv[1], "r");
    if (!in) {
        std::perror(argv[1]);
        return 1;
    }
    std::vector<int> ids;
    std::vector<double> xyz;
    int id;
    double x, y, z;
    while (std::fscanf(in, "%d %lf %lf %lf", &id, &x, &y, &z) == 4) {
        ids.push_back(id);
        xyz.push_back(x);
        xyz.push_back(y);
        xyz.push_back(z);
    }
    std::fclose(in);

    auto start = std::chrono::steady_clock::now();
    voro::pre_container pcon(-1, 1, -1, 1, -1, 1, false, false, false);
    for (std::size_t i = 0; i < ids.size(); ++i) pcon.put(ids[i], xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
    int nx, ny, nz;
    pcon.guess_optimal(nx, ny, nz);
    voro::container con(-1, 1, -1, 1, -1, 1, nx, ny, nz, false, false, false, 8);
    pcon.setup(con);

    std::vector<double> vertices, normals, areas, volumes, centroids;
    std::vector<int> face_vertices, neighbours, cell_ids;
    std::vector<double> v, n, a;
    std::vector<int> fv, nb;
    voro::voronoicell_neighbor c;
    voro::c_loop_all loop(con);
    if (loop.start()) do {
            if (!con.compute_cell(c, loop)) continue;
            double px, py, pz, cx, cy, cz;
            loop.pos(px, py, pz);
            c.vertices(px, py, pz, v);
            c.face_vertices(fv);
            c.neighbors(nb);
            c.normals(n);
            c.face_areas(a);
            c.centroid(cx, cy, cz);
            cell_ids.push_back(loop.pid());
            vertices.insert(vertices.end(), v.begin(), v.end());
            face_vertices.insert(face_vertices.end(), fv.begin(), fv.end());
            neighbours.insert(neighbours.end(), nb.begin(), nb.end());
            normals.insert(normals.end(), n.begin(), n.end());
            areas.insert(areas.end(), a.begin(), a.end());
            volumes.push_back(c.volume());
            centroids.push_back(px + cx);
            centroids.push_back(py + cy);
            centroids.push_back(pz + cz);
        } while (loop.inc());
    double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();

    double total = 0;
    for (double vol : volumes) total += vol;
    std::printf(
        "{\"compute_ms\": %.4f, \"cells\": %zu, \"vertices\": %zu, \"faces\": %zu, "
        "\"total_volume\": %.12g, \"blocks\": [%d, %d, %d]}\n",
        ms, volumes.size(), vertices.size() / 3, neighbours.size(), total, nx, ny, nz);
    return volumes.size() == ids.size() ? 0 : 1;
}
