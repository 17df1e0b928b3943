// The body of an unordered (any-hit) walk of the segment (t_min, t_max) of origin + t direction
// through the analytic spheres (both roots) and the BVH: textually included by the functions of
// scene.glsl that need one, after defining SCENE_WALK_SPHERE_HIT(sphere, t) and
// SCENE_WALK_TRIANGLE_HIT(tri) (statements run for every hit; they may return) and
// SCENE_WALK_DONE (the value returned when the walk ends). No include guard: included per use.
    for (uint i = 0u; i < scene_header.sphere_count; ++i) {
        SceneSphere sphere = scene_spheres[i];
        float t_wall[2];
        if (!scene_sphere_roots(origin, direction, sphere, t_wall[0], t_wall[1])) continue;
        for (int k = 0; k < 2; ++k) {
            float t = t_wall[k];
            if (!(t > t_min && t < t_max)) continue;
            SCENE_WALK_SPHERE_HIT(sphere, t);
        }
    }
    if (scene_header.node_count == 0u) return SCENE_WALK_DONE;

    vec3 inv_direction = scene_safe_inverse(direction);
    float t_enter;
    if (!scene_intersect_box(scene_nodes[0].bounds_min, scene_nodes[0].bounds_max, origin, inv_direction, t_min,
                             t_max, t_enter)) {
        return SCENE_WALK_DONE;
    }
    uint stack_node[SCENE_BVH_STACK_SIZE];
    uint size = 0u;
    uint node = 0u;
    for (;;) {
        SceneBvhNode n = scene_nodes[node];
        if (n.count > 0u) {
            for (uint i = n.first; i < n.first + n.count; ++i) {
                SceneTriangle tri = scene_triangles[i];
                float t;
                vec2 bary;
                if (scene_intersect_triangle(origin, direction, tri.v0, tri.e1, tri.e2, t_min, t_max, t, bary)) {
                    SCENE_WALK_TRIANGLE_HIT(tri);
                }
            }
        } else {
            uint left = node + 1u;
            uint right = n.first;
            float t_left;
            float t_right;
            bool hit_left = scene_intersect_box(scene_nodes[left].bounds_min, scene_nodes[left].bounds_max, origin,
                                                inv_direction, t_min, t_max, t_left);
            bool hit_right = scene_intersect_box(scene_nodes[right].bounds_min, scene_nodes[right].bounds_max,
                                                 origin, inv_direction, t_min, t_max, t_right);
            if (hit_left && hit_right) {
                if (size < SCENE_BVH_STACK_SIZE) {
                    stack_node[size] = right;
                    ++size;
                }
                node = left;
                continue;
            }
            if (hit_left || hit_right) {
                node = hit_left ? left : right;
                continue;
            }
        }
        if (size == 0u) break;
        --size;
        node = stack_node[size];
    }
    return SCENE_WALK_DONE;
