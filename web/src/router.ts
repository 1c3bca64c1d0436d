// Hash routes: #/map (default), #/survey, #/calibrate, #/devices, #/firmware, #/diagnostics/<tag_id>, #/login. Pure parsing.

export type Route =
  | { name: 'map' }
  | { name: 'survey' }
  | { name: 'calibrate' }
  | { name: 'devices' }
  | { name: 'firmware' }
  | { name: 'diagnostics'; tagId: string | null }
  | { name: 'login' };

export function parseRoute(hash: string): Route {
  const parts = hash.replace(/^#\/?/, '').split('/').filter((p) => p !== '');
  switch (parts[0]) {
    case 'survey':
      return { name: 'survey' };
    case 'calibrate':
      return { name: 'calibrate' };
    case 'devices':
      return { name: 'devices' };
    case 'firmware':
      return { name: 'firmware' };
    case 'login':
      return { name: 'login' };
    case 'diagnostics':
      return { name: 'diagnostics', tagId: parts[1] ? decodeURIComponent(parts[1]) : null };
    default:
      return { name: 'map' };
  }
}

export function routeHash(r: Route): string {
  if (r.name === 'diagnostics') return r.tagId ? `#/diagnostics/${encodeURIComponent(r.tagId)}` : '#/diagnostics';
  return `#/${r.name}`;
}
