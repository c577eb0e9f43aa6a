// What the refining pass is decided from (renderer/camera_pass.cpp, refinementOf): per row of
// camera.comp's leftOutImage, the sum of its bounds squared and of what its pixels are at
// least, so that the image itself need not be read back.
layout(local_size_x = 64) in;
layout(rgba32f, binding = 5) uniform readonly image2D leftOutImage;
layout(std430, binding = 3) writeonly buffer RowSums { vec2 rowSums[]; };
uniform ivec2 imageSize;

void main() {
  int y = int(gl_GlobalInvocationID.x);
  if (y >= imageSize.y) return;
  vec2 sum = vec2(0.0);
  for (int x = 0; x < imageSize.x; ++x) {  // at most Limits::kMaxImageSide
    vec2 pixel = imageLoad(leftOutImage, ivec2(x, y)).rg;
    sum += vec2(pixel.r * pixel.r, pixel.g);
  }
  rowSums[y] = sum;
}
