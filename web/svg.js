// The server's SVG pictures (flow field, snapshots, J and R curves) in <img>
// elements. They are fetched (so the token goes along) and shown through
// object URLs; the router revokes a view's URLs when it goes.

import { request } from './api.js';

let objectUrls = [];

export async function pictureUrl(path) {
  const blob = await request(path, { as: 'blob' });
  const url = URL.createObjectURL(blob);
  objectUrls.push(url);
  return url;
}

export function showPicture(img, url) {
  return new Promise((resolve, reject) => {
    img.onload = () => resolve(img);
    img.onerror = () => reject(new Error('the picture could not be drawn'));
    img.src = url;
  });
}

// Shows a freshly fetched picture in img, and lets the one it replaces go.
export async function replacePicture(img, path) {
  const url = await pictureUrl(path);
  const old = img.getAttribute('src');
  await showPicture(img, url);
  if (old && old.startsWith('blob:') && old !== url) {
    URL.revokeObjectURL(old);
    objectUrls = objectUrls.filter((u) => u !== old);
  }
}

export function revokeAll() {
  for (const url of objectUrls) URL.revokeObjectURL(url);
  objectUrls = [];
}
