// See index.html. The query string names the file: ?file=/path/in/the/server.glb
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { KTX2Loader } from 'three/addons/loaders/KTX2Loader.js';

const result = document.getElementById('result');
const size = 256;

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
  const scene = new THREE.Scene();
  scene.add(gltf.scene);
  scene.add(new THREE.AmbientLight(0xffffff, 0.3));
  const light = new THREE.DirectionalLight(0xffffff, 3);
  light.position.set(0.3, 1, -1);
  scene.add(light);
  // A grazing view across the plane: the far texels are minified.
  const camera = new THREE.PerspectiveCamera(40, 1, 0.01, 10);
  camera.position.set(0, 0.12, 0.7);
  camera.lookAt(0, 0, -0.3);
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
