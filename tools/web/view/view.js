// See index.html. The query string names the file: ?file=/path/in/the/server.glb
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { KTX2Loader } from 'three/addons/loaders/KTX2Loader.js';

const result = document.getElementById('result');
const size = 256;
// The camera (vertical field of view in degrees, Y up) and the light
// (direction towards it, intensity), in the glTF's metres: the fields of
// matmip's PlaneView, which `matmip compare-frames` reads.
const view = {
  size,
  position: [0, 0.1, 0.45],
  target: [0, 0, 0.262],
  fov: 40,
  light_direction: [0.3, 1, -1],
  light_intensity: 3,
};

function describe(texture) {
  if (!texture) return null;
  return {
    compressed: texture.isCompressedTexture === true,
    levels: texture.mipmaps ? texture.mipmaps.length : 0,
    generateMipmaps: texture.generateMipmaps,
    width: texture.image ? texture.image.width : 0,
    colorSpace: texture.colorSpace,
  };
}

async function main() {
  const file = new URLSearchParams(location.search).get('file');
  const renderer = new THREE.WebGLRenderer({ antialias: false, preserveDrawingBuffer: true });
  renderer.setSize(size, size);
  document.body.appendChild(renderer.domElement);
  const ktx2 = new KTX2Loader()
    .setTranscoderPath('/node_modules/three/examples/jsm/libs/basis/')
    .detectSupport(renderer);
  const gltf = await new GLTFLoader().setKTX2Loader(ktx2).loadAsync(file);
  // Reinhard per channel, then sRGB: the tone map of matmip's renderers.
  renderer.toneMapping = THREE.ReinhardToneMapping;
  renderer.toneMappingExposure = 1;
  const scene = new THREE.Scene();
  scene.add(gltf.scene);
  // One directional light and no ambient term, as `matmip compare-frames`
  // renders the same view (the view is reported with the result).
  const light = new THREE.DirectionalLight(0xffffff, view.light_intensity);
  light.position.set(...view.light_direction);
  scene.add(light);
  // A grazing view across the first plane, inside its edges: the far texels
  // are minified many times.
  const camera = new THREE.PerspectiveCamera(view.fov, 1, 0.01, 10);
  camera.position.set(...view.position);
  camera.lookAt(...view.target);
  renderer.render(scene, camera);
  const materials = [];
  gltf.scene.traverse((o) => { if (o.isMesh && !materials.includes(o.material)) materials.push(o.material); });
  const gl = renderer.getContext();
  const pixels = new Uint8Array(size * size * 4);
  gl.readPixels(0, 0, size, size, gl.RGBA, gl.UNSIGNED_BYTE, pixels);
  let lit = 0;
  for (let i = 0; i < pixels.length; i += 4) lit += pixels[i] + pixels[i + 1] + pixels[i + 2] > 30 ? 1 : 0;
  result.textContent = JSON.stringify({
    three: THREE.REVISION,
    view,
    materials: materials.map((material) => ({
      name: material.name,
      anisotropy: material.anisotropy,
      textures: {
        map: describe(material.map),
        normalMap: describe(material.normalMap),
        roughnessMap: describe(material.roughnessMap),
        metalnessMap: describe(material.metalnessMap),
        aoMap: describe(material.aoMap),
        anisotropyMap: describe(material.anisotropyMap),
      },
    })),
    litPixels: lit / (size * size),
    png: renderer.domElement.toDataURL('image/png'),
  });
}

main().catch((e) => { result.textContent = JSON.stringify({ error: String(e && e.stack || e) }); });
